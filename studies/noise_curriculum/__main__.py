from studies.noise_curriculum import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
