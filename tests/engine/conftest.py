import os
import sys

# make the helper module (engine_cases) importable whatever pytest's import mode
_here = os.path.dirname(os.path.abspath(__file__))
if _here not in sys.path:
    sys.path.insert(0, _here)
