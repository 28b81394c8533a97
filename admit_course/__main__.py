import sys

try:
    from admit_course.cli import main
except KeyboardInterrupt:      # Ctrl-C while the package is still being imported
    print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    sys.exit(130)

sys.exit(main())
