from studies.imitation_warm_start import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
