import sys

from admit_course.cli import main

sys.exit(main())
