import os
import sys

try:
    from admit_course.cli import exit_now, launch
except KeyboardInterrupt:      # Ctrl-C while the package is still being imported
    print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    os._exit(130)

exit_now(launch())
