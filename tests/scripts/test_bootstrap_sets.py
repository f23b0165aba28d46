#!/usr/bin/python3
"""scripts/bootstrap.sh's per-purpose sets.

1. The `run` set (what scripts/run.sh installs on a fresh machine) covers
   what configuring and building the host preset found: every package
   dir (Foo_DIR), pkg-config library, the GCC compiler, ninja and cmake
   of this build's CMakeCache.txt belongs to a Debian package that is in
   the set or that a package of the set depends on (Depends/Pre-Depends,
   followed through the installed packages).
2. The `run` set holds none of the test-only tooling (emulators,
   cross compilers, clang, foreign-architecture libraries).
3. `test` and the default are every set; an unknown set is refused (exit 2).

usage: test_bootstrap_sets.py BOOTSTRAP_SH CMAKE_CACHE
"""
import os
import re
import subprocess
import sys

failures = []

# Found by the configure but optional (the build goes on without them): they
# belong to the test set, not to the main job's. Each with where it is optional.
OPTIONAL = {
    "libncurses-dev": "qfusion-monitor, built only where ncurses is found (platform/monitor/CMakeLists.txt)",
}


def fail(msg):
    failures.append(msg)
    print("FAIL: " + msg)


def listing(bootstrap, *sets):
    r = subprocess.run(["bash", bootstrap, "--list", *sets], capture_output=True, text=True)
    return r.returncode, [l for l in r.stdout.split("\n") if l], r.stderr


def owner(path):
    """The Debian package owning path (following symlinks), or None."""
    for p in (path, os.path.realpath(path)):
        r = subprocess.run(["dpkg", "-S", p], capture_output=True, text=True)
        if r.returncode == 0:
            return r.stdout.split(":")[0].split(",")[0].strip()
    return None


def depends(pkg):
    r = subprocess.run(["dpkg-query", "-W", "-f=${Depends}, ${Pre-Depends}", pkg],
                       capture_output=True, text=True)
    out = set()
    for alt in r.stdout.split(","):
        for name in alt.split("|"):
            name = re.sub(r"\(.*?\)", "", name).strip().split(":")[0]
            if name:
                out.add(name)
    return out


def closure(roots):
    seen, todo = set(), list(roots)
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        todo.extend(depends(p) - seen)
    return seen


def found_paths(cache):
    entries = {}
    with open(cache) as f:
        for line in f:
            m = re.match(r"^([A-Za-z0-9_]+):(PATH|FILEPATH|STRING|INTERNAL)=(.*)$", line.strip())
            if m:
                entries[m.group(1)] = m.group(3)
    paths = []
    for k, v in entries.items():
        if k.startswith(("CMAKE_", "qfusion_", "Python3_", "_")) or not v.startswith("/usr/"):
            continue
        if k.endswith(("_DIR", "_LIBRARY", "_INCLUDE_PATH", "_INCLUDE_DIR")):
            paths.append((k, v))
        elif k.startswith("pkgcfg_lib_"):
            paths.append((k, v))
    # The compiler: the host preset's GCC (the clang, asan-with-clang and fuzz
    # presets' clang is the test set's; the cache holds no compiler id).
    cxx = entries.get("CMAKE_CXX_COMPILER", "")
    if cxx and "clang" not in os.path.realpath(cxx):
        paths.append(("CMAKE_CXX_COMPILER", cxx))
    for k in ("CMAKE_MAKE_PROGRAM", "CMAKE_COMMAND"):
        if entries.get(k, "").startswith("/"):
            paths.append((k, entries[k]))
    return paths


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    bootstrap, cache = sys.argv[1], sys.argv[2]
    rc, run_set, err = listing(bootstrap, "run")
    if rc != 0 or not run_set:
        fail("bootstrap.sh --list run: exit %d, %d packages (%s)" % (rc, len(run_set), err.strip()))
        return 1

    # 1. The host build's findings are covered by the run set.
    covered = closure(run_set)
    paths = found_paths(cache)
    optional_found = set()
    if len(paths) < 6:
        fail("%s: only %d found packages/tools (expected the compiler, ninja, cmake and >= 3 packages)"
             % (cache, len(paths)))
    for key, path in paths:
        pkg = owner(path)
        if pkg is None:
            fail("%s = %s: no Debian package owns it" % (key, path))
        elif pkg not in covered and pkg in OPTIONAL:
            print("ok   %s: %s is optional: %s" % (key, pkg, OPTIONAL[pkg]))
            optional_found.add(pkg)
        elif pkg not in covered:
            fail("%s = %s: package %s is not in the run set %s nor a dependency of it" % (key, path, pkg, run_set))
        else:
            print("ok   %s: %s (%s)" % (key, pkg, path))

    # 2. No test-only tooling in the main job's set.
    for p in run_set:
        if ":" in p or re.match(r"^(qemu-|crossbuild-|clang|libclang|valgrind|busybox|slurm|munge|tmux)", p):
            fail("run set holds %s (test-only tooling)" % p)

    # 3. test == default == the union; an unknown set is refused.
    _, test_set, _ = listing(bootstrap, "test")
    _, default_set, _ = listing(bootstrap)
    if test_set != default_set:
        fail("--list test and --list differ")
    for name in ("run", "results", "bench"):
        _, s, _ = listing(bootstrap, name)
        missing = [p for p in s if p not in test_set]
        if missing:
            fail("set %s has packages the test set lacks: %s" % (name, missing))
    for p in optional_found:
        if p not in test_set:
            fail("optional %s is not in the test set either" % p)
    rc, _, _ = listing(bootstrap, "no-such-set")
    if rc != 2:
        fail("an unknown set gave exit %d, expected 2" % rc)
    print("%d packages in the run set, %d in the test set" % (len(run_set), len(test_set)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
