"""A stronger teacher? The oracle's student against gap:3's on Table 1's protocol, on the same imitation budget.

Both students are the imitation warm start of ``hwround train`` (``imitation:``), before any RL: 20,000 decisions
of the teacher cloned, then 3 DAgger rounds of 10,000 decisions the network drives and the teacher labels,
2 epochs each, the same seeds. Only the teacher differs:

- gap:3's student: ``train_dagger_gap3`` (config ``da3c_train_imitation``, its frame-0 network; retired: its card
  is ``models/retired/train_dagger_gap3.json``);
- the oracle's student: ``runs/dagger_oracle/best.zip`` (config ``dagger_oracle``; not shipped unless it wins).

Each is evaluated by its own ``hwround evaluate`` command on the protocol's episodes (train, seed 0, the same
episodes per level); this script reads those results and the imitation summaries and writes
``out/studies/teacher_comparison/teacher_comparison.md`` (then ``python -m studies.teacher_comparison --pack``):

    .venv/bin/python -m benchmarks.teacher_comparison
"""

from __future__ import annotations

import json
from pathlib import Path

from hwround.outputs import atomic_write_text, made_by
from hwround.reporting import table
from studies.kept import Members
from studies.rule_comparison import STUDY as TABLE1
from studies.teacher_comparison import STUDY

ROOT = Path(__file__).resolve().parents[2]
#: (teacher, its student's Table 1 result, the imitation summary: a model card, or a run's imitation.json kept in
#: this study's archive)
STUDENTS = (
    ("gap:3", "table1_train_learned", "models/retired/train_dagger_gap3.json"),
    ("oracle", "table1_train_dagger_oracle", "runs/dagger_oracle/imitation.json"),
)


def _imitation(data: dict) -> dict:
    return data.get("imitation", data)  # a model card holds it under "imitation"


def _kept(name: str, own: Members, table1: Members) -> dict:
    """``name`` from this study's archive, else Table 1's, else the repository (a retired model's card)."""
    for members in (own, table1):
        if name in members.files:
            return members.json(name)
    return json.loads((ROOT / name).read_text())


def main() -> None:
    rows, fits, commands = [], [], []
    own, table1 = STUDY.members(), TABLE1.members()
    for teacher, name, summary in STUDENTS:
        result = _kept(f"{name}.json", own, table1)
        commands.append(f"- {teacher}'s student: `{result['command']}`")
        for s in result["summary"]:
            rows.append(
                [teacher, s["level"], s["episodes"], f"{s['reaches']:.3f}", f"{s['crashes']:.3f}"]
                + [f"{s['time_overs']:.3f}", f"{s['share_not_permitted']:.2f}"]
            )
        im = _imitation(_kept(summary, own, table1))
        last = im["rounds"][-1]["epochs"][-1]
        shares = " / ".join(f"{x:.2f}" for x in im["share_per_state"])
        fits.append(
            [teacher, im["decisions"], shares, f"{last['accuracy']:.3f}", f"{last['np_recall']:.3f}"]
            + [f"{last['np_precision']:.3f}", f"{im['wall_s'] / 60:.0f}"]
        )
    lines = [
        "# A stronger teacher? The oracle's student against gap:3's",
        "",
        f"{made_by('python -m studies.teacher_comparison.report')}, from the results of these commands:",
        "",
        *commands,
        "",
        "The students of the imitation warm start (20,000 decisions cloned, 3 DAgger rounds of 10,000, 2 epochs "
        "each, the same seeds), before any RL; only the teacher differs. Table 1's protocol (train, seed 0, the "
        "same episodes per level).",
        "",
        table(["teacher", "level", "episodes", "reach", "crash", "time-over", "Not Permitted share"], rows),
        "",
        "How well each student fits its teacher (held-out tenth of the last DAgger round's data, last epoch):",
        "",
        table(
            [
                "teacher",
                "decisions",
                "teacher's P / NP / C",
                "accuracy",
                "Not Permitted recall",
                "Not Permitted precision",
                "imitation wall (min)",
            ],
            fits,
        ),
        "",
    ]
    out = atomic_write_text(ROOT / STUDY.data / "teacher_comparison.md", "\n".join(lines))
    print(f"{out.read_text()}\nwrote {out} (then python -m studies.teacher_comparison --pack)")


if __name__ == "__main__":
    main()
