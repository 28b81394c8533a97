import os
import sys

try:
    from admit_course.cli import exit_now, launch

    code = launch()
except KeyboardInterrupt:      # Ctrl-C while the package is still being imported, or before the launcher holds it
    print("interrupted (Ctrl-C)", file=sys.stderr, flush=True)
    os._exit(130)

exit_now(code)
