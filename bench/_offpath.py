"""Import first in every bench script: bench/coverings.py, bench/viewer.py and
bench/sweep.py are named like the packages they measure, so the script's own folder
(sys.path[0]) would shadow ``import coverings`` / ``import viewer`` / ``import sweep``
(numba's cache also re-imports them by name). The real packages are imported with the
folder off sys.path, which binds the names in sys.modules; the folder then goes back (at
the end), so that spawned worker processes, which inherit sys.path and re-run the script,
find this module again."""

import importlib
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_rest = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
sys.path[:] = _rest
for _name in ("coverings", "viewer", "kinematics", "sweep"):
    importlib.import_module(_name)
sys.path.append(_HERE)
