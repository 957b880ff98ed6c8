"""``python -m agents.zoo --write`` regenerates the zoo files; ``--path ALGO`` prints one's path."""

import argparse

from . import path, write

parser = argparse.ArgumentParser(prog="python -m agents.zoo", description=__doc__)
group = parser.add_mutually_exclusive_group(required=True)
group.add_argument("--write", action="store_true", help="regenerate agents/zoo/<algo>.yml from agents/hyperparams.py")
group.add_argument("--path", metavar="ALGO", help="print the path of the zoo file of ALGO (ppo, sac, td3)")
args = parser.parse_args()
if args.write:
    for p in write():
        print(p)
else:
    print(path(args.path))
