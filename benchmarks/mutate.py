"""Mutation testing of the library's core (``make mutate``): mutmut plants small bugs (a flipped sign,
``<`` for ``<=``, a changed constant, a dropped argument) one at a time and runs the tests that reach
the mutated function; a mutant no test notices "survives". Prints the kill rate per module and the
survivors, and writes them to ``build/mutation/report.md``.

mutmut runs in a copy of the project (``build/mutation``), so the working tree is never touched. Its
results are kept there and, after every run, in ``benchmarks/mutation_results.tsv`` (committed: a new
checkout has no ``build/``), with each function's mutmut hash; a run first puts the recorded results
back for the functions whose hash is unchanged, so it tests only mutants without a result
(``--fresh`` starts over). Numba-compiled functions (decorated with ``@njit``) are not mutated: mutmut leaves decorated
functions alone, and a kernel mutant would need its own compilation (minutes); the kernels are held to
the numpy reference by tests/test_kernels.py and benchmarks/verify_kernels.py instead.

Usage: python benchmarks/mutate.py [--minutes N] [--fresh] [--survivors [--and-unrun]] [--timeouts] [--report-only]
                                  [PATTERN ...]
  PATTERN: mutant names to run, fnmatch style (default every mutant), e.g. "ellipgrasp.wrench.*";
  --survivors: run the unexplained survivors so far again (after adding tests), those the patterns match;
  --and-unrun: with --survivors, the mutants without a result too;
  --timeouts: the mutants stopped for time so far again (those the patterns match), alone or with the above.
"""

from __future__ import annotations

import argparse
import collections
import fnmatch
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutation"

#: The modules under test (the issue's list: the grasp, wrench and cone models, the methods, meshes,
#: sampling and planning, and the soft-contact, data-set and physics work).
MUTATE = ["src/ellipgrasp/grasp.py", "src/ellipgrasp/wrench.py", "src/ellipgrasp/cones.py", "src/ellipgrasp/units.py",
          "src/ellipgrasp/_validate.py", "src/ellipgrasp/evaluation.py", "src/ellipgrasp/result.py",
          "src/ellipgrasp/methods/*", "src/ellipgrasp/mesh/*", "src/ellipgrasp/dataset/*", "src/ellipgrasp/physics/*"]

#: The tests mutmut may run: all but the ones that check pages, layout and the browser view, or run the
#: paper's studies (they call the library in subprocesses, which never see a mutant, or take minutes).
TESTS = ["tests", "--ignore=tests/test_docs.py", "--ignore=tests/test_layout.py", "--ignore=tests/test_view.py",
         "--ignore=tests/test_reproduce.py", "-m", "not slow"]

#: Survivors explained (equivalent, or why a test is not worth having): lines
#: ``function: numbers | kind | reason``; the report counts them per module and lists the rest.
EXPLAINED = ROOT / "benchmarks" / "mutation_survivors.txt"

#: The results of every run so far: ``path<TAB>function<TAB>mutmut's hash of it<TAB>exit codes``, the
#: codes of its mutants 1, 2, ... comma-separated (empty: not run).
RECORD = ROOT / "benchmarks" / "mutation_results.tsv"

#: Kinds of explanation that say no input tells the mutant apart (left out of the score).
EQUIVALENT_KINDS = ("equivalent", "restated default", "import time")

#: A mutant is stopped (and counted as killed: "timeout") after this many times its tests' wall time
#: in the clean run plus a second, or twice that in CPU time. mutmut's default, 15, lets a mutant that
#: loops (a range's step dropped) hold a worker for over an hour where the tests of a function take
#: minutes; 3 stopped mutants that only changed a message, their tests slowed by the other worker and
#: by Dask's processes on two cores (``--timeouts`` runs the timed-out mutants again).
TIMEOUT_MULTIPLIER = 6.0

#: What the tests read besides the sources and tests.
ALSO_COPY = ["README.md", "CONTRIBUTING.md", "docs", "examples", "benchmarks"]

#: mutmut 3.8's names for a mutant's exit codes (``mutmut.stats.status_by_exit_code``), kept here so
#: that the report reads the record without mutmut installed; any other code is "suspicious".
STATUS_BY_EXIT_CODE = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped",
                       35: "suspicious", 36: "timeout", 37: "caught by type check", -24: "timeout", 24: "timeout",
                       152: "timeout", 255: "timeout", -11: "segfault", -9: "segfault"}


def _status(code: int | None) -> str:
    """The status of a mutant's exit code ("interrupted", 2, and None: not run)."""
    return "not run" if code in (None, 2) else STATUS_BY_EXIT_CODE.get(code, "suspicious")


def _config() -> str:
    listed = lambda items: "[" + ", ".join(json.dumps(item) for item in items) + "]"
    return ("\n[tool.mutmut]\n"
            'source_paths = ["src/"]\n'
            f"only_mutate = {listed(MUTATE)}\n"
            f"also_copy = {listed(ALSO_COPY)}\n"
            f"pytest_add_cli_args_test_selection = {listed(TESTS)}\n"
            'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x"]\n'
            f"timeout_multiplier = {TIMEOUT_MULTIPLIER}\n")


def prepare(fresh: bool) -> None:
    """The copy mutmut works in: sources (with their numba caches, so the kernels load instead of
    compiling), tests, pages, and pyproject.toml with the [tool.mutmut] section."""
    if fresh and WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir(parents=True, exist_ok=True)
    for name in ["src", "tests", *ALSO_COPY]:
        source, target = ROOT / name, WORK / name
        if source.is_dir():
            shutil.copytree(source, target, dirs_exist_ok=True, ignore=shutil.ignore_patterns("*.egg-info"))
        else:
            shutil.copy2(source, target)
    (WORK / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text() + _config())
    # numba checks a cached kernel against its own file's stamp only, not against the files of the
    # kernels it calls: a cache kept in the mutants' copy from older sources can load stale machine code
    # (it did: an old optimal-weights fallback). The kernels are never mutated, so the checkout's own
    # cache (valid after `ellipgrasp warmup`) replaces the copy's.
    cache = Path("src/ellipgrasp/methods/_kernels/__pycache__")
    if (WORK / "mutants" / cache).exists():
        shutil.rmtree(WORK / "mutants" / cache)
        if (ROOT / cache).is_dir():
            shutil.copytree(ROOT / cache, WORK / "mutants" / cache)
    if not fresh:
        restore_record()


def _mutant_prefix(path: str) -> str:
    """mutmut's name of a source file's module in its mutants' names: ``src/pkg/__init__.py`` -> ``pkg``."""
    return (path.removeprefix("src/").removesuffix(".py").replace("/", ".") + ".").replace(".__init__.", ".")


def read_record() -> dict[str, dict[str, tuple[str, list[int | None]]]]:
    """source path -> {function: (hash, exit codes of its mutants 1..N)} from :data:`RECORD`."""
    record: dict[str, dict[str, tuple[str, list[int | None]]]] = collections.defaultdict(dict)
    for line in RECORD.read_text(encoding="utf-8").splitlines() if RECORD.exists() else []:
        if line and not line.startswith("#"):
            source, function, digest, codes = line.split("\t")
            record[source][function] = (digest, [int(code) if code else None for code in codes.split(",")])
    return record


def _metas() -> dict[str, Path]:
    """source path -> mutmut's record of it in the copy (``mutants/src/...py.meta``)."""
    return {str(meta.relative_to(WORK / "mutants")).removesuffix(".meta"): meta
            for meta in sorted((WORK / "mutants").rglob("*.py.meta"))}


def save_record() -> None:
    """Writes the copy's results into :data:`RECORD`: a function's results as the copy has them, with
    the recorded ones of the mutants the copy has not run where its hash is unchanged; the recorded
    files the copy lacks are kept."""
    record = read_record()
    for source, meta in _metas().items():
        data, prefix = json.loads(meta.read_text()), _mutant_prefix(source)
        codes: dict[str, dict[int, int | None]] = collections.defaultdict(dict)
        for name, code in data["exit_code_by_key"].items():
            function, _, number = name.removeprefix(prefix).rpartition("__mutmut_")
            codes[function][int(number)] = code
        kept = record.get(source, {})
        record[source] = {}
        for function, found in sorted(codes.items()):
            digest, recorded = data["hash_by_function_name"][function], kept.get(function, ("", []))
            if recorded[0] == digest:  # the same function: a result either side counts
                found = {n: recorded[1][n - 1] if code is None and n <= len(recorded[1]) else code
                         for n, code in found.items()}
            record[source][function] = (digest, [found.get(n) for n in range(1, max(found) + 1)])
    lines = ["# python benchmarks/mutate.py: source\tfunction\tmutmut's hash\texit codes of mutants 1..N (empty: not run)"]
    lines += [f"{source}\t{function}\t{digest}\t" + ",".join("" if code is None else str(code) for code in codes)
              for source, functions in sorted(record.items()) for function, (digest, codes) in functions.items()]
    RECORD.write_text("\n".join(lines) + "\n", encoding="utf-8")


def restore_record() -> None:
    """Puts the recorded results into the copy's records where the copy has none, for the functions
    whose hash the copy shares (mutmut drops a function's results when its hash changes)."""
    metas = _metas()
    for source, functions in read_record().items():
        meta = metas.get(source, WORK / "mutants" / (source + ".meta"))
        data = json.loads(meta.read_text()) if meta.exists() else {
            "exit_code_by_key": {}, "hash_by_function_name": {},
            "type_check_error_by_key": {}, "durations_by_key": {}, "estimated_durations_by_key": {}}
        hashes, prefix = data["hash_by_function_name"], _mutant_prefix(source)
        for function, (digest, codes) in functions.items():
            if hashes.setdefault(function, digest) != digest:
                continue
            for number, code in enumerate(codes, 1):
                name = f"{prefix}{function}__mutmut_{number}"
                if data["exit_code_by_key"].get(name) is None:
                    data["exit_code_by_key"][name] = code
        meta.parent.mkdir(parents=True, exist_ok=True)
        meta.write_text(json.dumps(data, indent=4))


def run(patterns: list[str], minutes: float | None) -> None:
    """``mutmut run`` in the copy; interrupted (its results so far kept) after ``minutes``."""
    mutmut = Path(sys.executable).with_name("mutmut")
    process = subprocess.Popen([str(mutmut), "run", "--max-children", str(os.cpu_count() or 2), *patterns], cwd=WORK,
                               start_new_session=True)
    try:
        process.wait(None if minutes is None else minutes * 60)
    except subprocess.TimeoutExpired:
        print(f"mutate: {minutes} minutes are up; stopping mutmut (its results so far are kept)", file=sys.stderr)
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(120)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


def edited(record: dict[str, dict[str, tuple[str, list[int | None]]]]) -> set[tuple[str, str]]:
    """(source, function) of the functions whose source is not what their results were recorded for
    (mutmut's hash of them differs, or they are not in the record): their mutants are renumbered
    and rerun at the next run. Empty without mutmut (its hash is its own)."""
    try:
        from mutmut.mutation.file_mutation import compute_function_hashes
    except ImportError:
        return set()
    found = set()
    for source, functions in record.items():
        path = ROOT / source
        current = compute_function_hashes(path.read_text(encoding="utf-8")) if path.exists() else {}
        found |= {(source, function) for function, digest in current.items()
                  if function not in functions or functions[function][0] != digest}
    return found


def results() -> dict[str, dict[str, str]]:
    """module -> {mutant name: status}, from :data:`RECORD`; the mutants of functions edited since
    their results were recorded count as not run."""
    table: dict[str, dict[str, str]] = collections.defaultdict(dict)
    record = read_record()
    stale = edited(record)
    for source, functions in record.items():
        module, prefix = source.removeprefix("src/").removesuffix(".py").replace("/", "."), _mutant_prefix(source)
        for function, (_, codes) in functions.items():
            for number, code in enumerate(codes, 1):
                table[module][f"{prefix}{function}__mutmut_{number}"] = _status(None if (source, function) in stale else code)
    return table


def explained() -> dict[str, tuple[str, str]]:
    """mutant name -> (kind, reason), from :data:`EXPLAINED`."""
    found: dict[str, tuple[str, str]] = {}
    for line in EXPLAINED.read_text(encoding="utf-8").splitlines() if EXPLAINED.exists() else []:
        if line.strip() and not line.startswith("#"):
            head, kind, reason = (part.strip() for part in line.split("|", 2))
            function, numbers = (part.strip() for part in head.rsplit(":", 1))
            for number in numbers.replace(",", " ").split():
                found[f"{function}__mutmut_{number}"] = (kind, reason)
    return found


def _percent(part: int, whole: int) -> str:
    return f"{100 * part / whole:.1f} %" if whole else "-"


def report(table: dict[str, dict[str, str]]) -> str:
    """The kill rate per module (killed, timed out and crashed, over those and the survivors and the
    mutants no test reaches; mutants not run yet are left out), how many of the killed timed out, how
    many survivors are explained in :data:`EXPLAINED`, the score (the kill rate without the survivors
    explained as equivalent) and the unexplained survivors by function.
    Length: one table and one listing, each a short loop."""
    reasons = explained()
    lines = [f"Mutation run of {time.strftime('%Y-%m-%d')} (python benchmarks/mutate.py)", "",
             "| module | mutants | killed | timed out | survived | explained | no tests | not run | kill rate | score |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    survivors: dict[str, dict[str, list[int]]] = collections.defaultdict(lambda: collections.defaultdict(list))
    totals: collections.Counter = collections.Counter()
    for module, statuses in sorted(table.items()):
        counts = collections.Counter(statuses.values())
        killed = counts["killed"] + counts["timeout"] + counts["segfault"]
        missed = counts["survived"] + counts["no tests"] + counts["suspicious"]
        totals.update(killed=killed, missed=missed, mutants=len(statuses), survived=counts["survived"],
                      untested=counts["no tests"], pending=counts["not run"], timeouts=counts["timeout"])
        known = [reasons[name][0] for name, status in statuses.items() if status == "survived" and name in reasons]
        same = sum(kind in EQUIVALENT_KINDS for kind in known)
        totals.update(explained=len(known), same=same)
        lines.append(f"| {module} | {len(statuses)} | {killed} | {counts['timeout']} | {counts['survived']} | {len(known)} | "
                     f"{counts['no tests']} | {counts['not run']} | {_percent(killed, killed + missed)} | "
                     f"{_percent(killed, killed + missed - same)} |")
        for name, status in sorted(statuses.items()):
            if status in ("survived", "no tests", "suspicious") and name not in reasons:
                function, _, number = name.rpartition("__mutmut_")
                survivors[function][status].append(int(number))
    whole = totals["killed"] + totals["missed"]
    lines.append(f"| all | {totals['mutants']} | {totals['killed']} | {totals['timeouts']} | {totals['survived']} | "
                 f"{totals['explained']} | {totals['untested']} | {totals['pending']} | {_percent(totals['killed'], whole)} | "
                 f"{_percent(totals['killed'], whole - totals['same'])} |")
    lines += ["", f"Survivors not explained in benchmarks/mutation_survivors.txt, by function "
                  f"({totals['missed'] - totals['explained']}; mutant numbers; `mutmut show NAME__mutmut_N` in "
                  "build/mutation shows one):", ""]
    for function, kinds in sorted(survivors.items()):
        parts = [f"{len(numbers)} {kind} ({', '.join(map(str, sorted(numbers)))})" if kind != "no tests" else
                 f"{len(numbers)} reached by no test" for kind, numbers in sorted(kinds.items())]
        lines.append(f"- {function}: " + "; ".join(parts))
    return "\n".join(lines) + "\n"


def _selection(patterns: list[str], survivors: bool, also_unrun: bool = False, timeouts: bool = False) -> list[str]:
    """The names to give mutmut. mutmut reruns every mutant a pattern names, results or not: so the
    patterns become the names of the mutants they match that have no result yet (the survivors so far
    that benchmarks/mutation_survivors.txt does not explain, with ``survivors``; both with
    ``also_unrun``; the mutants stopped for time, with ``timeouts``, alone or besides those). Patterns
    that match no recorded mutant (a first run) go to mutmut as they are; the functions edited since
    their results were recorded go as ``function__mutmut_*`` where mutants without a result are wanted."""
    if not patterns and not survivors and not timeouts:
        return []  # mutmut itself runs only the mutants without a result
    missed = ("survived", "no tests", "suspicious")
    wanted = set(missed if survivors else ()) | ({"timeout"} if timeouts else set())
    if also_unrun or not wanted:
        wanted.add("not run")
    matched = {name: status for statuses in results().values() for name, status in statuses.items()
               if not patterns or any(fnmatch.fnmatchcase(name, p) for p in patterns)}
    if not matched and not (survivors or timeouts):
        return list(patterns)
    known = explained()  # a survivor explained away runs every test that reaches it again: minutes each
    names = [name for name, status in matched.items() if status in wanted and not (status in missed and name in known)]
    if "not run" in wanted:  # an edited function's mutants are numbered anew: all of them, by a pattern
        names += sorted(name for source, function in edited(read_record())
                        if (name := f"{_mutant_prefix(source)}{function}__mutmut_*")
                        and (not patterns or any(fnmatch.fnmatchcase(name, p) for p in patterns)))
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("patterns", nargs="*", help="mutant names to run (fnmatch), default all")
    parser.add_argument("--minutes", type=float, default=None, help="stop mutmut after this long (results kept)")
    parser.add_argument("--fresh", action="store_true", help="forget earlier results and start over")
    parser.add_argument("--survivors", action="store_true",
                        help="run again only the mutants that survived so far and are not explained (those "
                             "the patterns match, if given), after new tests")
    parser.add_argument("--and-unrun", action="store_true",
                        help="with --survivors: also the mutants without a result (those the patterns match)")
    parser.add_argument("--timeouts", action="store_true",
                        help="run again the mutants stopped for time so far (those the patterns match)")
    parser.add_argument("--report-only", action="store_true", help="print the report of the results so far")
    args = parser.parse_args(argv)
    if (WORK / "mutants").is_dir():
        save_record()  # a run stopped without the script (killed) left its results in the copy only
    if not args.report_only:
        patterns = _selection(args.patterns, args.survivors, args.and_unrun, args.timeouts)
        if (args.survivors or args.timeouts or args.patterns) and not patterns:  # an empty list runs every mutant
            print("mutate: no " + ("survivors" if args.survivors else "timed-out mutants" if args.timeouts else
                                   "mutants without a result") + " to run", file=sys.stderr)
        else:
            prepare(args.fresh)
            run(patterns, args.minutes)
            save_record()
    text = report(results())
    WORK.mkdir(parents=True, exist_ok=True)  # a new checkout has no build/ yet
    (WORK / "report.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
