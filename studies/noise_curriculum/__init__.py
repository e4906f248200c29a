"""The paper's Table 3: D-A3C and Noised D-A3C (trained through a curriculum of growing camera noise) in the
noised environment, and the robustness curve of both over the noise scale; the from-scratch recipe's models
(`table3_rl_*`, `robustness_noise_rl`) and the earlier imitation recipe's (`table3_*`, `robustness_noise`), with
their training runs (`python -m studies.noise_curriculum`; train and evaluate again: `python -m
studies.noise_curriculum.run --help`).
"""

from studies.kept import Claim, KeptStudy, above, outcome

ORDER = ("table3.md", "robustness_noise_rl.md", "table3_imitation.md", "robustness_noise.md")
NOISED = ("table3_rl_noised_noised_da3c", "models/noised_da3c_scratch.zip")
PLAIN = ("table3_rl_noised_da3c", "models/train_da3c_scratch.zip")
CLAIMS = (
    Claim("Noised D-A3C reaches in the noised env", "0.967", outcome(*NOISED, "reaches", 0.967, higher=True)),
    Claim("Noised D-A3C's crashes in the noised env", "0.021", outcome(*NOISED, "crashes", 0.021, higher=False)),
    Claim("D-A3C reaches in the noised env", "0.899", outcome(*PLAIN, "reaches", 0.899, higher=True)),
    Claim("Noised D-A3C reaches more often than D-A3C there", "0.967 against 0.899", above(NOISED, PLAIN)),
    Claim("Noised D-A3C crashes less than D-A3C there", "0.021 against 0.043", above(PLAIN, NOISED, key="crashes")),
)

STUDY = KeptStudy("noise_curriculum", "Table 3: the noise curriculum", order=ORDER, claims=CLAIMS)
