#!/usr/bin/env python3
"""Mutation testing: does the suite catch a small planted bug?

Each mutant (tools/mutants.toml) replaces one exact piece of text in one file
by another. The tool applies them one at a time to a COPY of the tree (a
scratch directory with its own build directory, reused across mutants and
across runs, so each mutant is an incremental build; ccache is used when it is
installed), builds, runs the mutant's ctest labels under a time bound, restores
the file and reports per mutant:

  caught        the build succeeded and at least one test failed (or timed out)
  survived      the build succeeded and every test passed: a test is missing
  stale         the text is not in the file (exactly once): the code moved, fix the mutant
  build-failed  the mutant does not compile (not a useful mutant: change it)

score = caught / (caught + survived).

  python3 tools/mutate.py --list
  python3 tools/mutate.py                          # every mutant
  python3 tools/mutate.py --ids qos-sensor-best-effort,eop-ut1-from-tt
  python3 tools/mutate.py --check                  # stale check only, no build
  python3 tools/mutate.py --report out.json        # also write the results as JSON

The working tree (tracked and untracked, not ignored files) is what is copied,
so tests not yet committed take part. Standard library only (Python >= 3.11).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_MUTANTS = REPO / "tools" / "mutants.toml"
# Inside the repository (ignored: /build*/) so that a CCACHE_BASEDIR covering the
# repository makes the first build of the copy hit the cache.
DEFAULT_SCRATCH = REPO / "build-mutate"


@dataclass
class Mutant:
    id: str
    file: str
    text: str
    replacement: str
    labels: list[str]
    note: str = ""
    tests: str = ""  # optional ctest -R regex narrowing the labels
    targets: list[str] = field(default_factory=list)  # build targets (default: those of its labels)

    @staticmethod
    def from_dict(d: dict, label_targets: dict[str, list[str]]) -> "Mutant":
        missing = [k for k in ("id", "file", "text", "replacement", "labels") if k not in d]
        if missing:
            raise ValueError(f"mutant {d.get('id', '?')}: missing {', '.join(missing)}")
        labels = d["labels"]
        if isinstance(labels, str):
            labels = [labels]
        if d["text"] == d["replacement"]:
            raise ValueError(f"mutant {d['id']}: replacement equals the text")
        targets = d.get("targets")
        if targets is None:
            unknown = [label for label in labels if label not in label_targets]
            if unknown:
                raise ValueError(f"mutant {d['id']}: no [targets] entry for label(s) {', '.join(unknown)}")
            targets = sorted({t for label in labels for t in label_targets[label]})
        return Mutant(d["id"], d["file"], d["text"], d["replacement"], list(labels), d.get("note", ""),
                      d.get("tests", ""), list(targets))


@dataclass
class Outcome:
    id: str
    result: str  # caught | survived | stale | build-failed
    seconds: float = 0.0
    detail: str = ""
    failed_tests: list[str] = field(default_factory=list)


def load_mutants(path: Path) -> list[Mutant]:
    with path.open("rb") as f:
        data = tomllib.load(f)
    label_targets = data.get("targets", {})
    mutants = [Mutant.from_dict(d, label_targets) for d in data.get("mutant", [])]
    seen: set[str] = set()
    for m in mutants:
        if m.id in seen:
            raise ValueError(f"duplicate mutant id {m.id}")
        seen.add(m.id)
    return mutants


def tree_files(repo: Path) -> list[str]:
    out = subprocess.run(["git", "-C", str(repo), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         check=True, capture_output=True).stdout
    return [p for p in out.decode().split("\0") if p and (repo / p).is_file()]


def sync_tree(repo: Path, dest: Path) -> int:
    """Copies the files whose content differs to dest (stamped now, so the build
    redoes what depends on them and nothing else); removes files no longer in the tree."""
    dest.mkdir(parents=True, exist_ok=True)
    files = tree_files(repo)
    wanted = set(files)
    copied = 0
    for rel in files:
        src, dst = repo / rel, dest / rel
        data = src.read_bytes()
        if dst.is_file() and dst.read_bytes() == data:
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(data)
        shutil.copymode(src, dst)
        copied += 1
    manifest = dest / ".mutate-manifest"
    if manifest.exists():
        for rel in manifest.read_text().splitlines():
            if rel and rel not in wanted and (dest / rel).is_file():
                (dest / rel).unlink()
    manifest.write_text("\n".join(files) + "\n")
    return copied


def run(cmd: list[str], cwd: Path, timeout: float, log: Path) -> tuple[int | None, str]:
    """Runs cmd; returns (exit code or None on time-out, tail of the output). Output goes to log."""
    with log.open("w") as out:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            proc.wait()
            rc = None
    text = log.read_text(errors="replace")
    return rc, "\n".join(text.splitlines()[-15:])


def configure(tree: Path, build: Path, build_type: str, log: Path) -> None:
    cmd = ["cmake", "-S", str(tree), "-B", str(build), f"-DCMAKE_BUILD_TYPE={build_type}"]
    if shutil.which("ccache"):
        cmd += ["-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DCMAKE_C_COMPILER_LAUNCHER=ccache"]
    rc, tail = run(cmd, tree, 900, log)
    if rc != 0:
        sys.exit(f"configure failed:\n{tail}")


def build_tree(build: Path, jobs: int, timeout: float, log: Path,
               targets: list[str] | None = None) -> tuple[int | None, str]:
    cmd = ["cmake", "--build", str(build), "-j", str(jobs)]
    if targets:
        cmd += ["--target", *targets]
    return run(cmd, build, timeout, log)


def ctest(build: Path, labels: list[str], tests: str, timeout: float, jobs: int, log: Path,
          stop_on_failure: bool = True) -> tuple[int | None, str]:
    cmd = ["ctest", "--test-dir", str(build), "-L", "^(" + "|".join(labels) + ")$", "--output-on-failure",
           "-j", str(jobs)]
    if tests:
        cmd += ["-R", tests]
    if stop_on_failure:
        cmd.append("--stop-on-failure")
    return run(cmd, build, timeout, log)


def failed_tests(log: Path) -> list[str]:
    names = []
    in_list = False
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("The following tests FAILED"):
            in_list = True
            continue
        if in_list and " - " in line:
            names.append(line.split(" - ", 1)[1].split(" (")[0].strip())
    return names


def apply(tree: Path, m: Mutant) -> tuple[str | None, str]:
    """Returns (original content, '') or (None, reason) when the mutant is stale."""
    path = tree / m.file
    if not path.is_file():
        return None, f"no file {m.file}"
    original = path.read_text()
    count = original.count(m.text)
    if count != 1:
        return None, f"text found {count} times in {m.file} (must be exactly once)"
    path.write_text(original.replace(m.text, m.replacement, 1))
    return original, ""


def restore(tree: Path, m: Mutant, original: str) -> None:
    path = tree / m.file
    path.write_text(original)
    # Newer than the object built from the mutant: the next build recompiles it.
    now = time.time()
    os.utime(path, (now, now))


def check_stale(mutants: list[Mutant], repo: Path) -> list[Outcome]:
    outcomes = []
    for m in mutants:
        path = repo / m.file
        n = path.read_text().count(m.text) if path.is_file() else -1
        if n != 1:
            outcomes.append(Outcome(m.id, "stale", detail=f"found {n} times in {m.file}" if n >= 0 else "no file"))
    return outcomes


def print_table(outcomes: list[Outcome]) -> None:
    width = max([len(o.id) for o in outcomes] + [10])
    for o in outcomes:
        extra = (" " + ", ".join(o.failed_tests[:3])) if o.failed_tests else ""
        detail = f"  ({o.detail})" if o.detail and o.result != "caught" else ""
        print(f"  {o.id:<{width}}  {o.result:<12} {o.seconds:6.0f} s{extra}{detail}")


def summary(outcomes: list[Outcome]) -> str:
    count = {k: sum(1 for o in outcomes if o.result == k) for k in ("caught", "survived", "stale", "build-failed")}
    scored = count["caught"] + count["survived"]
    score = f"{count['caught']}/{scored} = {100.0 * count['caught'] / scored:.0f} %" if scored else "n/a"
    parts = ", ".join(f"{v} {k}" for k, v in count.items())
    survivors = [o.id for o in outcomes if o.result == "survived"]
    text = f"mutation score {score} ({parts})"
    if survivors:
        text += "\nsurvived: " + ", ".join(survivors)
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mutants", type=Path, default=DEFAULT_MUTANTS, help="mutant list (TOML)")
    ap.add_argument("--ids", default="", help="comma-separated ids to run, in that order (default: all)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--check", action="store_true", help="only check that every mutant's text is in the tree")
    ap.add_argument("--scratch", type=Path, default=DEFAULT_SCRATCH, help="copy of the tree and its build dir")
    ap.add_argument("--build-type", default="RelWithDebInfo")
    ap.add_argument("--jobs", type=int, default=2, help="build jobs")
    ap.add_argument("--ctest-jobs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant for its tests")
    ap.add_argument("--build-timeout", type=float, default=1800.0, help="seconds per mutant for its build")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the labels")
    ap.add_argument("--report", type=Path, help="write the outcomes as JSON")
    args = ap.parse_args()

    mutants = load_mutants(args.mutants)
    if args.ids:
        wanted = [i.strip() for i in args.ids.split(",") if i.strip()]
        unknown = sorted(set(wanted) - {m.id for m in mutants})
        if unknown:
            sys.exit(f"unknown mutant ids: {', '.join(unknown)}")
        by_id = {m.id: m for m in mutants}
        mutants = [by_id[i] for i in dict.fromkeys(wanted)]  # in the order given
    if args.list:
        width = max(len(m.id) for m in mutants)
        for m in mutants:
            print(f"{m.id:<{width}}  {m.file}  [{','.join(m.labels)}]  {m.note}")
        print(f"{len(mutants)} mutants")
        return 0
    if args.check:
        stale = check_stale(mutants, REPO)
        print_table(stale) if stale else print(f"all {len(mutants)} mutants apply")
        return 1 if stale else 0

    tree = args.scratch / "tree"
    # The build dir sits in the copy as build/ sits in the repository, so that paths
    # relative to it are the same and ccache (with CCACHE_BASEDIR) hits the
    # repository build's objects for every file a mutant did not touch.
    build = tree / "build"
    logs = args.scratch / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    copied = sync_tree(REPO, tree)
    print(f"tree copied to {tree} ({copied} files changed), build dir {build}", flush=True)
    configure(tree, build, args.build_type, logs / "configure.log")
    rc, tail = build_tree(build, args.jobs, args.build_timeout, logs / "build-baseline.log")
    if rc != 0:
        sys.exit(f"the unmutated tree does not build:\n{tail}")
    if not args.no_baseline:
        labels = sorted({label for m in mutants for label in m.labels})
        rc, tail = ctest(build, labels, "", args.timeout * 2, args.ctest_jobs, logs / "ctest-baseline.log",
                         stop_on_failure=False)
        if rc != 0:
            sys.exit(f"the unmutated tree fails its tests (labels {', '.join(labels)}):\n{tail}")
        print(f"baseline: labels {', '.join(labels)} pass", flush=True)

    outcomes: list[Outcome] = []
    dirty: set[str] = set()
    for k, m in enumerate(mutants, 1):
        t0 = time.time()
        print(f"[{k}/{len(mutants)}] {m.id} ({m.file}) ...", end=" ", flush=True)
        original, why = apply(tree, m)
        if original is None:
            o = Outcome(m.id, "stale", detail=why)
        else:
            try:
                rc, tail = build_tree(build, args.jobs, args.build_timeout, logs / f"{m.id}.build.log", m.targets)
                if rc != 0:
                    o = Outcome(m.id, "build-failed", detail=tail.splitlines()[-1] if tail else "")
                else:
                    log = logs / f"{m.id}.ctest.log"
                    rc, tail = ctest(build, m.labels, m.tests, args.timeout, args.ctest_jobs, log)
                    if rc is None:
                        o = Outcome(m.id, "caught", detail="tests timed out")
                    elif rc != 0:
                        o = Outcome(m.id, "caught", failed_tests=failed_tests(log))
                    else:
                        o = Outcome(m.id, "survived", detail=m.note)
            finally:
                # The restored file is stamped now: whichever later build includes a target
                # that was built with this mutation rebuilds it. A mutant runs only the
                # tests of its labels, whose targets it has just built, so it never runs a
                # binary still carrying an earlier mutation.
                restore(tree, m, original)
                dirty.update(m.targets)
        o.seconds = time.time() - t0
        print(o.result + (f" ({', '.join(o.failed_tests[:2])})" if o.failed_tests else ""), flush=True)
        outcomes.append(o)
    if dirty:  # leave the copy's binaries unmutated for the next run
        build_tree(build, args.jobs, args.build_timeout, logs / "build-restore.log", sorted(dirty))
    print()
    print_table(outcomes)
    print(summary(outcomes))
    if args.report:
        args.report.write_text(json.dumps([o.__dict__ for o in outcomes], indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
