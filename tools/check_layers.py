#!/usr/bin/env python3
"""Fails on any #include edge that goes up the layers (docs/architecture.md).

Every project header is included with its prefix, "calib/<layer>/<name>.hpp";
the layer of a source file is its folder. A file may include its own layer and
the layers below it, as the table says, and nothing else of the project. The
build enforces the same through per-library include roots; this check also
catches what the build cannot see (a relative "../x.hpp", a header no target
compiles yet). Standard library only, so any python3 runs it.

  tools/check_layers.py [REPO]     exit 0 clean, 1 with every bad edge listed
  tools/check_layers.py --self-test
"""
import pathlib
import re
import sys
import tempfile

# folder -> include layers it may use (its own included).
ALLOWED = {
    "fsw/common": {"common"},
    "fsw/core": {"core"},
    "fsw/task": {"core", "task"},
    "fsw/dds": {"common", "core", "task", "dds"},
    "fsw/app": {"common", "core", "task", "dds", "app"},
    "sim": {"common", "core", "task", "sim"},
    "sim/dds": {"common", "core", "task", "dds", "sim", "sim/dds"},
    "ground": {"common", "core", "task", "sim", "ground"},
    "ground/dds": {"common", "core", "task", "dds", "sim", "ground", "ground/dds"},
}
# The calib-ground executable registers the monitor subcommand: the top of the tree.
FILE_EXTRA = {"ground/main.cpp": {"ground/dds"}}
# Headers of other projects a layer must not pull in (flight code stays DDS-,
# file- and heap-library-free below the adapter).
FORBIDDEN_SYSTEM = {
    "fsw/common": ("dds/", "ceres", "toml", "nlohmann", "CLI/", "GeographicLib"),
    "fsw/core": ("dds/", "ceres", "toml", "nlohmann", "CLI/", "GeographicLib"),
    "fsw/task": ("dds/", "ceres", "toml", "nlohmann", "CLI/", "GeographicLib"),
}
GENERATED = {"calib_topics.h"}  # idlc output, the DDS layers only
GENERATED_USERS = {"fsw/dds", "fsw/app", "sim/dds", "ground/dds"}

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def layer_of(rel: str):
    folder = str(pathlib.PurePosixPath(rel).parent)
    return folder if folder in ALLOWED else None


def check(repo: pathlib.Path):
    errors = []
    for path in sorted(repo.glob("**/*")):
        if path.suffix not in (".cpp", ".hpp", ".h") or "build" in path.relative_to(repo).parts[:1]:
            continue
        rel = path.relative_to(repo).as_posix()
        layer = layer_of(rel)
        in_tests = rel.startswith("tests/")
        if layer is None and not in_tests:
            continue
        allowed = ALLOWED.get(layer, set()) | FILE_EXTRA.get(rel, set())
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            kind, target = m.groups()
            where = f"{rel}:{n}"
            if ".." in pathlib.PurePosixPath(target).parts:
                errors.append(f"{where}: relative include \"{target}\" (use the calib/ prefix)")
                continue
            if target.startswith("calib/"):
                dep = str(pathlib.PurePosixPath(target).parent)[len("calib/"):]
                if not in_tests and dep not in allowed:
                    errors.append(f"{where}: {layer} may not include {target} (layer {dep})")
                continue
            if in_tests:
                continue
            if target in GENERATED:
                if layer not in GENERATED_USERS:
                    errors.append(f"{where}: {layer} may not include the generated DDS types {target}")
                continue
            if kind == '"':
                errors.append(f"{where}: project include without its prefix: \"{target}\"")
                continue
            for bad in FORBIDDEN_SYSTEM.get(layer, ()):
                if target.startswith(bad):
                    errors.append(f"{where}: {layer} may not include <{target}>")
    return errors


def self_test() -> int:
    cases = {
        "fsw/core/a.cpp": ('#include "calib/core/b.hpp"\n', True),
        "fsw/core/c.cpp": ('#include "calib/task/d.hpp"\n', False),
        "fsw/task/e.cpp": ("#include <dds/dds.h>\n", False),
        "sim/f.cpp": ('#include "calib/ground/g.hpp"\n', False),
        "sim/h.cpp": ('#include "calib/sim/dds/i.hpp"\n', False),
        "ground/j.cpp": ('#include "../sim/k.hpp"\n', False),
        "ground/l.cpp": ('#include "m.hpp"\n', False),
        "ground/main.cpp": ('#include "calib/ground/dds/n.hpp"\n', True),
        "ground/o.cpp": ('#include "calib/ground/dds/n.hpp"\n', False),
        "tests/core/p.cpp": ('#include "calib/ground/q.hpp"\n#include "fd.hpp"\n', True),
    }
    failures = 0
    for rel, (text, clean) in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            root = pathlib.Path(tmp)
            (root / rel).parent.mkdir(parents=True)
            (root / rel).write_text(text)
            got_clean = not check(root)
            if got_clean != clean:
                failures += 1
                print(f"self-test: {rel} with {text.strip()!r}: expected {'clean' if clean else 'an error'}")
    print(f"check_layers self-test: {len(cases) - failures}/{len(cases)} cases as expected")
    return 1 if failures else 0


def main() -> int:
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    repo = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent)
    errors = check(repo)
    for e in errors:
        print(e)
    print(f"check_layers: {len(errors)} bad include edge(s)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
