from studies.human_decisions import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
