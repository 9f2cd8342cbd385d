"""Import first in every bench script: bench/coverings.py and bench/viewer.py are named
like the packages they measure, so the script's own folder (sys.path[0]) must not shadow
``import coverings`` / ``import viewer`` (numba's cache also re-imports them by name).
The folder moves to the end of sys.path (spawned worker processes inherit the path and
still find this module)."""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE] + [_HERE]
