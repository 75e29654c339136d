"""Write the golden simulation vectors (the committed ``sim_vectors/`` set) into a folder."""

import os

from emulator.errors import CbmError
from emulator.vectors import write_vectors, load_vectors, check_case


def configure(p):
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the vector set into")
    p.add_argument("--check", action="store_true",
                   help="instead of writing, replay the set in DIR on the emulator and report")


def main(args):
    if args.check:
        failed = 0
        for case in load_vectors(args.out):
            problems = check_case(case)
            print(f"{case.name}: {'ok' if not problems else 'FAIL: ' + problems[0]}")
            failed += bool(problems)
        return 1 if failed else 0
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CbmError(f"--out {args.out} exists and is not a folder")
    names = write_vectors(args.out)
    print(f"wrote {len(names)} cases to {args.out}: {', '.join(names)}")
    return 0
