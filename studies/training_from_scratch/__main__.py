from studies.training_from_scratch.run import main

if __name__ == "__main__":
    raise SystemExit(main())
