from studies.aggressiveness_sweep import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
