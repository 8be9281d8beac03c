#!/usr/bin/env python3
"""Fail when a commit after 9e46ddd (the last before the third wave's issues) has a subject over 72 characters.

Without that commit in the history (a shallow clone) it says so and passes: there is nothing to compare.
LANDED names the commits of session 6 that reached main before this check first ran in CI; main's history
is not rewritten, so they stay, by name. Every other commit is held to the limit.
"""
import subprocess
import sys

BASE = "9e46ddd"
LIMIT = 72
LANDED = frozenset("4749b95 9a606d9 43a420d 41b8970 32f5648 702c5cd 2b18d52 8d06050 baef642 6886f3b f783213 "
                   "84c8f1f".split())


def main() -> int:
    try:
        subprocess.run(["git", "cat-file", "-e", f"{BASE}^{{commit}}"], check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError):
        print(f"subjects: commit {BASE} is not in this clone's history; nothing checked")
        return 0
    out = subprocess.run(["git", "log", "--abbrev=7", "--format=%h %s", f"{BASE}..HEAD"], check=True,
                         capture_output=True,
                         text=True).stdout.splitlines()
    long = [line for line in out
            if len(line.split(" ", 1)[1]) > LIMIT and not any(line.startswith(h) for h in LANDED)]
    for line in long:
        print(f"subjects: {line.split(' ', 1)[0]} has a subject of {len(line.split(' ', 1)[1])} characters "
              f"(at most {LIMIT})")
    print(f"subjects: {len(out)} commits after {BASE}, {len(long)} over {LIMIT} characters "
          f"(besides the {len(LANDED)} named in LANDED)")
    return 1 if long else 0


if __name__ == "__main__":
    sys.exit(main())
