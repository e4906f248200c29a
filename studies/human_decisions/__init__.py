"""The paper's Table 4 on the project's own recordings: the agent's stay / enter decisions frame by frame against
those of recorded drivers (here the project's rule drivers, recorded on a lanelet2 map of the campus roundabout
and replayed), with the baselines and the protocol on that map (`python -m studies.human_decisions.run`, then
`python -m studies.human_decisions`). The real people's test is the real-drivers study.
"""

from studies.kept import Claim, KeptStudy, Members

ORDER = ("replay_own_map/replay.md", "map_campus_protocol.md")
AGENT = "models/train_da3c_scratch.zip"
REPLAY = "replay_own_map/replay.json"
#: The paper's match percentages (Table 4): its lowest, of comparison #1.
PAPER_MATCH = 0.81288


def _rows(members: Members) -> dict[str, dict]:
    if REPLAY not in members.files:
        return {}
    return {r["policy"]: r for r in members.json(REPLAY)["results"] if r["reference"] == "recorded drivers"}


def _agent_match(members: Members) -> tuple[str, bool | None]:
    row = _rows(members).get(AGENT)
    if row is None:
        return "-", None
    return f"{row['match']:.3f} ({AGENT})", row["match"] >= PAPER_MATCH


def _above_waiting(members: Members) -> tuple[str, bool | None]:
    rows = _rows(members)
    if AGENT not in rows or "wait" not in rows:
        return "-", None
    agent, wait = rows[AGENT]["match"], rows["wait"]["match"]
    return f"{agent:.3f} against {wait:.3f} (always stay)", agent > wait


CLAIMS = (
    Claim("the agent's decisions match the drivers' on most frames", "0.813-0.845 (Table 4)", _agent_match),
    Claim("a good match: above a policy that always stays", "(not measured in the paper)", _above_waiting),
)

STUDY = KeptStudy(
    "human_decisions",
    "Table 4: agreement with recorded decisions (the project's own recordings)",
    order=ORDER,
    claims=CLAIMS,
)
