"""A results folder as a ledger: what it is, which of its run folders a table counts, and why it leaves out the others.

A results folder of ``reproduce``::

    OUT/protocol.json     what the folder is (its record): the env and protocol of every run in it, the entries of its
                          rows, the rows and seeds asked so far; written when the folder is made
    OUT/runs/ROW/seedS/   a finished run each (result.json, evaluations.npz, config.yml, ...), renamed in place whole
    OUT/superseded/       runs moved aside (``--redo``, corrupt runs): never counted, never deleted
    OUT/table.md, results.csv, learning_curves.png, diagnostics_ROW.png: rebuilt from the runs alone

``reproduce`` refuses a call whose env or protocol (:data:`FOLDER_FIELDS`) differs from the record's unless it is
given ``--redo``, refuses an existing folder that is not one of ours, and a record of a version it does not read.
``reproduce``, ``table`` and ``plot`` refuse a folder whose ``runs/``, row, run or ``superseded/`` folder is a symbolic
link (:func:`check_links`), and write each of the folder's files to a temporary name renamed over it, so a link there
(a ``cp -rs`` copy's) is replaced and a file hard-linked elsewhere (``cp -al``) keeps its other names' content. A
table counts a run only when:

* its folder is of the layout ``runs/ROW/seedS`` (``seed0.bak``, ``seed0 (copy)``, ``seed00`` are never counted);
* its files are whole and of the right types (:func:`load_result`);
* its identity, the row and seed its ``result.json`` and ``spec`` record, is its folder's, and no other folder
  records the same identity (two such folders are an error that names both);
* the protocol it was made under (its own ``spec``; for a run of before that record, the folder's record with what
  the run recorded itself: env, budget, episodes) is the folder's;
* the entry keys its ``config.yml`` records are those of its row's other runs (the record's, where it has them).

Every run left out is named, with the reason, on stderr and in ``table.md``. The table's header is derived from the
runs it counts, never from ``protocol.json`` alone: an edited record can make a table leave runs out, not relabel them.
"""

import json
import math
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_hopper import registry
from sb3_hopper.common.checks import shown
from sb3_hopper.common.files import write_atomically
from sb3_hopper.experiments.protocol import Protocol, counted, result_row, run_spec
from sb3_hopper.run import accepted_overrides, load_spec_entry

# The marker of a results folder's record (protocol.json); a record without it is of before it (still ours)
FOLDER_FORMAT = "sb3-hopper results folder"
FOLDER_VERSION = 2
# The fields of a Protocol that make a folder what it is: every run in it was made under them. Rows and seeds grow
# from call to call; the SAC engine names its own rows (NAME_sbx); the device and diagnostics do not change a result
FOLDER_FIELDS = ("env_id", "timesteps", "eval_freq", "eval_episodes", "final_episodes", "eval_envs", "vec_env", "extra")
# Why a run that records its spec (made since config.yml is written) and has no config.yml is not counted
MISSING_CONFIG = "its config.yml is missing (the run was made after it was written): its entry cannot be checked"
# A finished run's folder under runs/ROW/: seedS, S written as an integer is (no sign, no leading zero)
RUN_FOLDER = re.compile(r"seed(0|[1-9][0-9]*)")
# The lock of reproduce (.lock), and the new one it replaces a linked lock with (.lock.PID.tmp), left by a kill
LOCK_FILE = re.compile(r"\.lock(\.[0-9]+\.tmp)?")
# A temporary run folder's name (reproduce writes a run there, then renames it seedS)
WORK_FOLDER = re.compile(r"\.seed(0|[1-9][0-9]*)\.tmp")

# What a finished run's result.json must hold for a table to count it: (the key, whether its value is right, what it
# must be); optional keys are checked where present
_INT, _NUMBER = "an integer", "a finite number"


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


REQUIRED_KEYS: tuple[tuple[str, Callable[[Any], bool], str], ...] = (
    ("row", lambda value: isinstance(value, str) and bool(value), "a row name"),
    ("seed", lambda value: _integer(value) and value >= 0, "an integer >= 0"),
    ("env", lambda value: isinstance(value, str) and bool(value), "an env id"),
    ("timesteps", lambda value: _integer(value) and value >= 1, "an integer >= 1"),
    ("performance", _finite, _NUMBER),
    ("auc", _finite, _NUMBER),
    ("auc_normalized", _finite, _NUMBER),
    ("evaluations", lambda value: _integer(value) and value >= 1, "an integer >= 1"),
)
OPTIONAL_KEYS: tuple[tuple[str, Callable[[Any], bool], str], ...] = (
    ("performance_std", _finite, _NUMBER),
    ("final_episodes", _integer, _INT),
    ("eval_envs", _integer, _INT),
    ("train_seconds", _finite, _NUMBER),
    ("spec", lambda value: isinstance(value, dict), "a mapping"),
)

# What a user who keeps the last model gets, beside the best weights' performance: "final" is the mean return of the
# last FINAL_EVALUATIONS periodic evaluations of a run, and a run "kept" what it learned when its final is at least
# KEPT x its performance (issue 16's criterion); "best_eval_at" is the timestep of the best periodic evaluation (the
# best weights'). All three come from evaluations.npz when the run is loaded.
FINAL_EVALUATIONS = 3
KEPT = 0.8


class FolderError(ValueError):
    """A results folder that cannot be used as asked: not one of ours, an unreadable record, two runs of one identity."""


def load_result(folder: Path) -> tuple[dict[str, Any] | None, str | None]:
    """A finished run's result, or None and what is wrong with the folder (a file unreadable, a value of the wrong type,
    no curve), naming the file."""
    try:
        result = json.loads((folder / "result.json").read_text())
    except (OSError, ValueError) as error:
        return None, f"result.json is unreadable ({type(error).__name__}: {error})"
    if not isinstance(result, dict):
        return None, f"result.json is {type(result).__name__}, not a mapping"
    missing = [key for key, _, _ in REQUIRED_KEYS if key not in result]
    if missing:
        return None, f"result.json lacks {', '.join(missing)}"
    for key, right, expected in (*REQUIRED_KEYS, *OPTIONAL_KEYS):
        if key in result and not right(result[key]):
            return None, f"result.json's {key} is {shown(result[key])}: expected {expected}"
    try:
        with np.load(folder / "evaluations.npz") as data:
            timesteps, results = np.asarray(data["timesteps"]), np.asarray(data["results"])
    except (OSError, ValueError, KeyError, EOFError) as error:
        return None, f"evaluations.npz is unreadable ({type(error).__name__})"
    numeric = all(np.issubdtype(array.dtype, np.number) for array in (timesteps, results))
    if not numeric or timesteps.ndim != 1 or results.ndim < 1 or len(timesteps) != len(results):
        return None, "evaluations.npz is not a curve (numeric timesteps and results, one row of returns a timestep)"
    if not len(timesteps) or not results.size:
        return None, "evaluations.npz is an empty curve"
    means = results.reshape(len(results), -1).mean(axis=1)
    if not np.all(np.isfinite(means)):
        return None, "evaluations.npz holds non-finite returns"
    result["best_eval_at"] = int(timesteps[int(np.argmax(means))])  # the first best, as EvalCallback saves it
    result["final"] = float(np.mean(means[-FINAL_EVALUATIONS:]))
    result["kept"] = bool(result["final"] >= KEPT * result["performance"])
    return result, None


def read_record(out: Path) -> dict[str, Any] | None:
    """
    A results folder's record (``protocol.json``), checked; None where there is none.

    :raises FolderError: it is unreadable, or not the record of a results folder (it names the file and the field)
    """
    path = out / "protocol.json"
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise FolderError(f"{path} is unreadable ({type(error).__name__}: {error})") from None
    if not isinstance(record, dict) or record.get("format", FOLDER_FORMAT) != FOLDER_FORMAT:
        raise FolderError(f"{path} is not the record of an sb3-hopper results folder (the protocol.json reproduce writes)")
    # Before its other fields: a record of a newer sb3-hopper may hold fields this one reads otherwise, or none
    if "version" in record and not (_integer(record["version"]) and 1 <= record["version"] <= FOLDER_VERSION):
        raise FolderError(
            f"{path} is of version {shown(record['version'])}: this sb3-hopper reads versions 1 to {FOLDER_VERSION} of a "
            "results folder's record (and records of before the field), so it neither reads nor rewrites this one; "
            "use the sb3-hopper that made the folder"
        )
    if "env_id" not in record:
        raise FolderError(f"{path} is not the record of an sb3-hopper results folder (the protocol.json reproduce writes)")
    record_protocol(record, path)  # its fields are of the right types
    entries = record.get("entries", {})
    if not (isinstance(entries, dict) and all(isinstance(keys, dict) for keys in entries.values())):
        raise FolderError(f"{path}: entries is {shown(entries)}: expected a mapping of rows to their entry keys")
    return record


def record_protocol(record: dict[str, Any], path: Path | str = "protocol.json") -> Protocol:
    """
    The protocol a folder's record gives (fields missing from a record of before them take their value of then).

    :raises FolderError: a field of the wrong type, naming it
    """
    fields = {key: value for key, value in record.items() if key in Protocol.__dataclass_fields__}
    fields = {"eval_envs": 1, **fields}  # before the option, one env at a time
    counts = ("timesteps", "eval_freq", "eval_episodes", "final_episodes", "eval_envs")
    frequencies = ("diagnostics_freq", "checkpoint_freq")  # 0: none
    checks: dict[str, tuple[Callable[[Any], bool], str]] = {
        **{key: (lambda value: _integer(value) and value >= 1, "an integer >= 1") for key in counts},
        **{key: (lambda value: _integer(value) and value >= 0, "an integer >= 0") for key in frequencies},
        "extra": (lambda value: isinstance(value, dict), "a mapping"),
        "seeds": (lambda value: isinstance(value, list) and all(_integer(seed) for seed in value), "a list of integers"),
        "rows": (lambda value: isinstance(value, list) and all(isinstance(row, str) for row in value), "a list of names"),
        **{key: (lambda value: isinstance(value, str), "a string") for key in ("env_id", "vec_env", "sac_backend", "device")},
    }
    for key, value in fields.items():
        right, expected = checks[key]
        if not right(value):
            raise FolderError(f"{path}: {key} is {shown(value)}: expected {expected}")
    for key in ("seeds", "rows"):
        if key in fields:
            fields[key] = tuple(fields[key])
    return replace(Protocol(), **fields)


def differences(folder: Protocol, wanted: Protocol) -> list[str]:
    """The fields of :data:`FOLDER_FIELDS` in which ``wanted`` differs from the folder's protocol, as sentences."""
    return [
        f"{key} {getattr(folder, key)!r} (this call: {getattr(wanted, key)!r})"
        for key in FOLDER_FIELDS
        if _normal(getattr(folder, key)) != _normal(getattr(wanted, key))
    ]


def check_ours(out: Path) -> dict[str, Any] | None:
    """
    The record of ``out`` when it is a results folder of ours; None when it is new (absent or empty).

    :raises FolderError: ``out`` is a file, or a folder with files and no record (it names what is there)
    """
    if out.exists() and not out.is_dir():
        raise FolderError(f"--out {out} is a file: give a folder (new, empty, or a results folder of reproduce)")
    record = read_record(out)
    check_links(out)
    if record is not None or not out.exists():
        return record
    there = sorted(path.name for path in out.iterdir() if not LOCK_FILE.fullmatch(path.name))
    if there:
        shown = ", ".join(there[:5]) + (f" and {len(there) - 5} more" if len(there) > 5 else "")
        raise FolderError(
            f"--out {out} is a folder that is not a results folder of reproduce (no protocol.json), and it holds "
            f"{shown}: nothing there is overwritten; give a new or empty folder"
        )
    return None


def check_rebuildable(out: Path) -> None:
    """
    ``table`` and ``plot`` rebuild files of ``out`` (``table.md``, ``results.csv``, the figures): only where it is a
    results folder of ours, by its record or, a folder of before the record, by a run's ``result.json`` under
    ``runs/ROW/seedS/`` (counted or not: the table names why not). A folder of a user's own with a ``runs/``
    (TensorBoard's name) keeps its files.

    :raises FolderError: ``out`` is not a folder, or not a results folder (nothing is written)
    """
    if not out.is_dir():
        raise FolderError(f"{out} is not a folder: give a results folder of reproduce")
    if read_record(out) is not None or any(out.glob("runs/*/seed*/result.json")):  # ours, counted or left out
        return
    raise FolderError(
        f"{out} is not a results folder of reproduce (no protocol.json, and no runs/ROW/seedS/result.json): "
        "nothing is written there; give the --out of a reproduce"
    )


def check_links(out: Path) -> None:
    """
    Refuse a results folder whose folders lead elsewhere: ``runs/`` or ``superseded/`` that is a symbolic link, a link
    to a folder (or to nothing) under ``runs/`` or a row folder, a link of a run folder's name (``seedS``,
    ``.seedS.tmp``) under a row. ``reproduce``
    writes runs into these folders and moves them aside there, and a table counts what they hold: through a link that
    would be another folder's (a ``cp -rs`` copy's original, another results folder). Links to files are read, and
    replaced when the folder writes its own (:func:`~sb3_hopper.common.files.write_atomically`). ``out`` itself may
    be a link: it is the folder named.

    :raises FolderError: naming the link and where it leads (nothing is written)
    """

    def leads_elsewhere(path: Path, run: bool = False) -> bool:
        """A link to a folder, to nothing (a folder would be made through it), or with ``run`` by a run folder's name."""
        named = run and bool(RUN_FOLDER.fullmatch(path.name) or WORK_FOLDER.fullmatch(path.name))
        return path.is_symlink() and (named or path.is_dir() or not path.exists())

    runs = out / "runs"
    links = [path for path in (runs, out / "superseded") if path.is_symlink()]
    rows = sorted(runs.iterdir()) if runs.is_dir() and not runs.is_symlink() else []
    links += [row for row in rows if leads_elsewhere(row)]
    for row in rows:
        if row.is_dir() and not row.is_symlink():
            links += [path for path in sorted(row.iterdir()) if leads_elsewhere(path, run=True)]
    if links:
        link = links[0]
        target = os.readlink(link)
        where = (out / link.relative_to(out).parent / target).resolve()
        outside = "" if where.is_relative_to(out.resolve()) else ", outside the results folder"
        more = f" (and {counted(len(links) - 1, 'more such link')})" if len(links) > 1 else ""
        raise FolderError(
            f"{link} is a symbolic link to {target}{outside}: a results folder's runs are written and counted in its own "
            f"folders only, so nothing is read or written through it; put a copy of what it leads to in its place "
            f"(cp -r) or move the link out of {out}{more}"
        )


def _normal(value: Any) -> Any:
    """A value as JSON holds it (tuples as lists, keys as strings), so that a record and a run compare alike."""
    return json.loads(json.dumps(value, sort_keys=True, default=str))


def entry_keys(row: str, protocol: Protocol) -> dict[str, Any]:
    """The keys of ``row``'s entry under ``protocol`` as its runs' ``config.yml`` records them (their budget aside)."""
    entry = load_spec_entry(run_spec(row, protocol.seeds[0] if protocol.seeds else 0, protocol))
    keys = yaml.safe_load(yaml.safe_dump(dict(entry.raw) if entry is not None else {}, sort_keys=False)) or {}
    return _normal({key: value for key, value in keys.items() if key != "n_timesteps"})


def write_record(out: Path, protocol: Protocol, record: dict[str, Any] | None) -> None:
    """
    Write the folder's record: ``protocol``'s fields, the rows and seeds asked so far (this call's added to the
    record's), the entry keys of this call's rows, the time the folder was made.
    """
    old = record or {}
    rows = list(dict.fromkeys([*old.get("rows", []), *protocol.rows]))
    seeds = sorted({*old.get("seeds", []), *protocol.seeds})
    entries = {**(old.get("entries") or {}), **{result_row(row, protocol): entry_keys(row, protocol) for row in protocol.rows}}
    written = {
        "format": FOLDER_FORMAT,
        "version": FOLDER_VERSION,
        "created": old.get("created", time.strftime("%Y-%m-%d %H:%M:%S")),
        **asdict(protocol),
        "rows": rows,
        "seeds": seeds,
        "entries": entries,
    }
    text = json.dumps(written, indent=2, default=str) + "\n"
    write_atomically(out / "protocol.json", lambda path: path.write_text(text))


def run_fields(result: dict[str, Any], folder: Path, legacy: Protocol | None) -> dict[str, Any]:
    """
    What a run was made under, of :data:`FOLDER_FIELDS` (``extra``: the overrides the run took): from its own ``spec``;
    for a run of before that record, the folder's record (``legacy``) with what the run recorded itself (its env,
    final episodes, evaluation envs, its budget in ``config.yml``, and from ``evaluations.npz`` its episodes an
    evaluation, and its steps between evaluations where the record's do not fit its curve).
    """
    spec = result.get("spec")
    if spec:
        options = spec.get("options") if isinstance(spec.get("options"), dict) else {}
        fields = {key: spec.get(key) for key in FOLDER_FIELDS if key not in ("extra", "vec_env")}
        return _normal({**fields, "vec_env": options.get("vec_env"), "extra": spec.get("overrides") or {},
                        "eval_at_start": spec.get("eval_at_start")})  # fmt: skip
    base = legacy or Protocol()
    fields = {key: getattr(base, key) for key in FOLDER_FIELDS}
    fields.update(env_id=result["env"], extra=_row_extra(result["row"], base.extra), eval_at_start=True)
    fields.update({key: result[key] for key in ("final_episodes", "eval_envs") if key in result})
    try:
        recorded = yaml.safe_load((folder / "config.yml").read_text())
        fields["timesteps"] = recorded["hyperparams"]["n_timesteps"]
    except (OSError, yaml.YAMLError, TypeError, KeyError):
        pass  # a run of before config.yml: its budget is the record's
    try:  # its evaluation schedule, as its curve has it: a record edited since does not relabel it
        with np.load(folder / "evaluations.npz") as curve:
            steps, shape = np.asarray(curve["timesteps"]), np.shape(curve["results"])
        if len(shape) == 2 and shape[0] == len(steps):
            fields["eval_episodes"] = int(shape[1])
            frequency = fields["eval_freq"]
            # An evaluation comes at the first step on or after each multiple of the frequency (past it by less than a
            # step of all the envs): each one in the next multiple's interval, else the curve's own spacing stands
            if len(steps) > 1 and not (
                isinstance(frequency, int) and frequency > 0 and np.all(np.diff(steps // frequency) == 1)
            ):
                fields["eval_freq"] = int(np.median(np.diff(steps)))
    except (OSError, ValueError, KeyError, EOFError):
        pass  # an unreadable curve: the run is left out for it elsewhere
    return _normal(fields)


def _row_extra(row: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The overrides of a protocol that ``row`` takes (all of them for a row the registry does not know)."""
    return accepted_overrides(row, extra) if row in registry.REGISTRY else dict(extra)


def protocol_fields(row: str, protocol: Protocol) -> dict[str, Any]:
    """What a run of ``row`` under ``protocol`` is made under, as :func:`run_fields` gives it."""
    fields = {key: getattr(protocol, key) for key in FOLDER_FIELDS}
    return _normal({**fields, "extra": _row_extra(row, protocol.extra), "eval_at_start": True})


def identity_problem(result: dict[str, Any], row: str, seed: int) -> str | None:
    """Why a run's recorded identity is not its folder's (``row``, ``seed``), or None."""
    spec = result.get("spec") or {}
    recorded = (result["row"], result["seed"])
    if recorded != (row, seed):
        return f"its result.json is of {recorded[0]} seed {recorded[1]}, its folder of {row} seed {seed}"
    if spec and spec.get("seed") != seed:
        return f"its result.json's spec is of seed {shown(spec.get('seed'))}, its folder of seed {seed}"
    options = spec.get("options")
    algo, engine = spec.get("algo"), options.get("engine", "sb3") if isinstance(options, dict) else "sb3"
    if isinstance(algo, str) and algo in registry.REGISTRY:
        try:
            trained = registry.on_engine(algo, engine).name
        except StopIteration:
            return f"its result.json's spec names {algo} on an engine without it ({shown(engine)})"
        if trained != row:
            return f"its result.json's spec trained {trained}, its folder is of {row}"
    return None


def _entry_of(folder: Path, run: dict[str, Any]) -> tuple[Any, str | None]:
    """The entry keys a run's ``config.yml`` records (its budget aside; None without the file, for a run of before it),
    or why it is unreadable or missing."""
    path = folder / "config.yml"
    if not path.is_file():
        return None, (MISSING_CONFIG if run.get("spec") else None)
    try:
        hyperparams = yaml.safe_load(path.read_text())["hyperparams"]
        if not (isinstance(hyperparams, dict) and all(isinstance(key, str) for key in hyperparams)):
            raise TypeError
        return _normal({key: value for key, value in hyperparams.items() if key != "n_timesteps"}), None
    except (OSError, yaml.YAMLError, TypeError, KeyError, ValueError) as error:
        return None, f"config.yml is not a run's record ({type(error).__name__})"


def to_stderr(message: str) -> None:
    """Print a warning on stderr (where a table's left-out runs are named by default)."""
    print(message, file=sys.stderr)


@dataclass
class FolderRuns:
    """
    What a table of a results folder counts.

    :param record: the folder's ``protocol.json`` (None where there is none)
    :param runs: the runs counted, their ``result.json`` with ``final``, ``kept`` and ``best_eval_at``, in table order
    :param fields: what every counted run was made under (:func:`run_fields`, ``extra`` aside); None when none counts
    :param left_out: ``(folder relative to the results folder, why)`` of every run folder not counted
    """

    record: dict[str, Any] | None
    runs: list[dict[str, Any]] = field(default_factory=list)
    fields: dict[str, Any] | None = None
    left_out: list[tuple[str, str]] = field(default_factory=list)


def scan(out: Path, warn: Callable[[str], None] = to_stderr) -> FolderRuns:
    """
    The runs a table of ``out`` counts and those it leaves out, each left out named through ``warn``.

    :raises FileNotFoundError: ``out`` has no ``runs`` folder
    :raises FolderError: the record is unreadable, or two run folders record one identity (it names both)
    """
    if not (out / "runs").is_dir():
        raise FileNotFoundError(f"{out} holds no runs (no {out / 'runs'} folder): give a results folder of reproduce")
    record = read_record(out)
    check_links(out)
    reference = record_protocol(record) if record is not None else None
    found = FolderRuns(record)
    candidates: list[tuple[dict[str, Any], Path]] = []
    for row_folder in sorted((out / "runs").iterdir()):
        if row_folder.name.startswith("."):
            continue
        if not row_folder.is_dir():
            found.left_out.append((str(row_folder.relative_to(out)), "not a row folder (runs/ROW/seedN)"))
            continue
        for folder in sorted(row_folder.iterdir()):
            name = str(folder.relative_to(out))
            if folder.name.startswith("."):  # a run being written (.seedN.tmp): it appears whole or not at all
                continue
            match = RUN_FOLDER.fullmatch(folder.name)
            if match is None or not folder.is_dir():
                found.left_out.append((name, "outside the layout runs/ROW/seedN (a copy?): never counted"))
                continue
            result, problem = load_result(folder)
            if result is None:
                found.left_out.append((name, str(problem)))
                continue
            problem = identity_problem(result, row_folder.name, int(match.group(1)))
            if problem is not None:
                found.left_out.append((name, problem))
            candidates.append((result, folder))
    # Two folders of one identity: the table cannot tell which is the run, and counts neither
    by_identity: dict[tuple[str, int], list[Path]] = {}
    for result, folder in candidates:
        by_identity.setdefault((result["row"], result["seed"]), []).append(folder)
    for (row, seed), folders in by_identity.items():
        if len(folders) > 1:
            named = " and ".join(str(folder.relative_to(out)) for folder in folders)
            raise FolderError(
                f"{named} both record the run {row} seed {seed}: keep the one that is its run (in runs/{row}/seed{seed}) "
                "and move the other out of runs/"
            )
    left = {name for name, _ in found.left_out}
    whole = [(result, folder) for result, folder in candidates if str(folder.relative_to(out)) not in left]
    if reference is None and whole:  # no record: the protocol most runs share stands for it
        made = [_without_extra(run_fields(result, folder, None)) for result, folder in whole]
        common = max(made, key=made.count)
    for result, folder in whole:
        name, row = str(folder.relative_to(out)), result["row"]
        fields = run_fields(result, folder, reference)
        wanted = protocol_fields(row, reference) if reference is not None else {**common, "extra": fields["extra"]}
        if fields != wanted:
            odd = "; ".join(f"{key} {shown(fields.get(key))} (the folder's: {shown(wanted.get(key))})"
                            for key in wanted if fields.get(key) != wanted.get(key))  # fmt: skip
            found.left_out.append((name, f"made under another protocol: {odd}"))
            continue
        found.runs.append(result)
        found.fields = _without_extra(fields)
    order = list(registry.REGISTRY)
    found.runs.sort(key=lambda run: (order.index(run["row"]) if run["row"] in order else len(order), run["seed"]))
    _check_entries(found, out)
    for name, why in found.left_out:
        warn(f"warning: {name} is left out: {why}")
    return found


def _without_extra(fields: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in fields.items() if key != "extra"}


def _check_entries(found: FolderRuns, out: Path) -> None:
    """Leave out the runs whose entry keys are not their row's: the record's, or those most of the row's runs share
    (the first seed's, on a tie). A run without ``config.yml`` (of before it) is counted unchecked."""
    recorded = (found.record or {}).get("entries") or {}
    entries: dict[int, Any] = {}
    for index, run in enumerate(found.runs):
        keys, problem = _entry_of(out / "runs" / run["row"] / f"seed{run['seed']}", run)
        if problem is not None:
            found.left_out.append((f"runs/{run['row']}/seed{run['seed']}", problem))
            entries[index] = problem  # never any row's entry
        elif keys is not None:
            entries[index] = keys
    for row in dict.fromkeys(run["row"] for run in found.runs):
        indices = [index for index, run in enumerate(found.runs) if run["row"] == row and index in entries]
        shared = [entries[index] for index in indices if not isinstance(entries[index], str)]
        if not shared and row not in recorded:
            continue
        reference = recorded.get(row, max(shared, key=shared.count) if shared else {})
        for index in indices:
            keys = entries[index]
            if isinstance(keys, str) or keys == reference:
                continue
            changed = ", ".join(sorted(key for key in {*keys, *reference} if keys.get(key) != reference.get(key)))
            why = f"made with other entry keys than its row's other runs: {changed}"
            found.left_out.append((f"runs/{row}/seed{found.runs[index]['seed']}", why))
    left = {name for name, _ in found.left_out}
    found.runs = [run for run in found.runs if f"runs/{run['row']}/seed{run['seed']}" not in left]
    if not found.runs:
        found.fields = None
