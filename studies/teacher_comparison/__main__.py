from studies.teacher_comparison import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
