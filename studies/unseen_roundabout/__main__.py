from studies.unseen_roundabout import STUDY

if __name__ == "__main__":
    raise SystemExit(STUDY.main())
