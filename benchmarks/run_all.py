"""`make bench`: run every benchmark script in this folder, one after the other.

Each script prints its own figures (medians, p99 and ratios against a
baseline measured in the same run). Pass names to run a subset:
``make bench ARGS="kinematics controller"``.
"""
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent


def main(argv):
    scripts = sorted(HERE.glob('bench_*.py'))
    if argv:
        scripts = [s for s in scripts if any(a in s.stem for a in argv)]
    failed = []
    for script in scripts:
        print(f'\n=== {script.stem} ===', flush=True)
        rc = subprocess.call([sys.executable, str(script)], cwd=HERE)
        if rc:
            failed.append(script.stem)
    if failed:
        print(f'\nfailed: {", ".join(failed)}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
