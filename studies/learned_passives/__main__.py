from studies.learned_passives import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
