#!/usr/bin/env python3
"""Fail when a commit after 9e46ddd (the last before the third wave's issues) has a subject over 72 characters.

Without that commit in the history (a shallow clone) it says so and passes: there is nothing to compare.
"""
import subprocess
import sys

BASE = "9e46ddd"
LIMIT = 72


def main() -> int:
    try:
        subprocess.run(["git", "cat-file", "-e", f"{BASE}^{{commit}}"], check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError):
        print(f"subjects: commit {BASE} is not in this clone's history; nothing checked")
        return 0
    out = subprocess.run(["git", "log", "--format=%h %s", f"{BASE}..HEAD"], check=True, capture_output=True,
                         text=True).stdout.splitlines()
    long = [line for line in out if len(line.split(" ", 1)[1]) > LIMIT]
    for line in long:
        print(f"subjects: {line.split(' ', 1)[0]} has a subject of {len(line.split(' ', 1)[1])} characters "
              f"(at most {LIMIT})")
    print(f"subjects: {len(out)} commits after {BASE}, {len(long)} over {LIMIT} characters")
    return 1 if long else 0


if __name__ == "__main__":
    sys.exit(main())
