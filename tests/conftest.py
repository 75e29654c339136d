import os
import sys

# the shared test helpers (tests/support: emu_spec, emu_cases, gateware_check, protocol_checks)
# importable whatever pytest's import mode
_support = os.path.join(os.path.dirname(os.path.abspath(__file__)), "support")
if _support not in sys.path:
    sys.path.insert(0, _support)
