import sys

from studies.real_drivers.report import main

if __name__ == "__main__":
    sys.exit(main())
