"""A results folder as a ledger: its layout, its record (``protocol.json``) as written, what its runs were made under.

A results folder of ``reproduce``::

    OUT/protocol.json     what the folder is (its record): the env and protocol of every run in it, the entries of its
                          rows, the rows and seeds asked so far; written when the folder is made
    OUT/runs/ROW/seedS/   a finished run each (result.json, evaluations.npz, config.yml, ...), renamed in place whole
    OUT/superseded/       runs moved aside (``--redo``, corrupt runs): never counted, never deleted
    OUT/table.md, results.csv, learning_curves.png, diagnostics_ROW.png: rebuilt from the runs alone

A run being written is in ``OUT/runs/ROW/.seedS.tmp/`` (:func:`work_dir`), renamed ``seedS`` once it is whole. This
module names the folder's parts and writes its record; :mod:`sb3_hopper.experiments.judge` holds the rules that
decide which of its runs a table counts (and why it leaves out the others), which runs a reproduction reuses, and
which folders it refuses. Each of the folder's files is written to a temporary name renamed over it, so a link there
(a ``cp -rs`` copy's) is replaced and a file hard-linked elsewhere (``cp -al``) keeps its other names' content.
"""

import contextlib
import json
import re
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_hopper import registry
from sb3_hopper.common.config import ConfigError, read_run_config
from sb3_hopper.common.files import write_atomically
from sb3_hopper.experiments.protocol import Protocol, result_row, run_dir, run_spec
from sb3_hopper.run import accepted_overrides, load_spec_entry

# The marker of a results folder's record (protocol.json); a record without it is of before it (still ours)
FOLDER_FORMAT = "sb3-hopper results folder"
FOLDER_VERSION = 2
# The fields of a Protocol that make a folder what it is: every run in it was made under them. Rows and seeds grow
# from call to call; the SAC engine names its own rows (NAME_sbx); the device and diagnostics do not change a result
FOLDER_FIELDS = ("env_id", "timesteps", "eval_freq", "eval_episodes", "final_episodes", "eval_envs", "vec_env", "extra")
# A finished run's folder under runs/ROW/: seedS, S written as an integer is (no sign, no leading zero)
RUN_FOLDER = re.compile(r"seed(0|[1-9][0-9]*)")
# The lock of reproduce (.lock), and the new one it replaces a linked lock with (.lock.PID.tmp), left by a kill
LOCK_FILE = re.compile(r"\.lock(\.[0-9]+\.tmp)?")
# A temporary run folder's name (reproduce writes a run there, then renames it seedS)
WORK_FOLDER = re.compile(r"\.seed(0|[1-9][0-9]*)\.tmp")


# What a user who keeps the last model gets, beside the best weights' performance: "final" is the mean return of the
# last FINAL_EVALUATIONS periodic evaluations of a run, and a run "kept" what it learned when its final is at least
# KEPT x its performance (issue 16's criterion); "best_eval_at" is the timestep of the best periodic evaluation (the
# best weights'). All three come from evaluations.npz when the run is loaded.
FINAL_EVALUATIONS = 3
KEPT = 0.8


class FolderError(ValueError):
    """A results folder that cannot be used as asked: not one of ours, an unreadable record, of another protocol, two
    runs of one identity."""


def work_dir(out: Path, row: str, seed: int, protocol: Protocol) -> Path:
    """The temporary folder that :func:`~sb3_hopper.experiments.reproduce.train_run` writes the run of (row, seed) into
    (``.seedN.tmp``, :data:`WORK_FOLDER`), beside its final one."""
    final = run_dir(out, result_row(row, protocol), seed)
    return final.parent / f".{final.name}.tmp"


def normal_form(value: Any) -> Any:
    """A value as JSON holds it (tuples as lists, keys as strings), so that a record and a run compare alike."""
    return json.loads(json.dumps(value, sort_keys=True, default=str))


def entry_keys(row: str, protocol: Protocol) -> dict[str, Any]:
    """The keys of ``row``'s entry under ``protocol`` as its runs' ``config.yml`` records them (their budget aside)."""
    entry = load_spec_entry(run_spec(row, protocol.seeds[0] if protocol.seeds else 0, protocol))
    keys = yaml.safe_load(yaml.safe_dump(dict(entry.raw) if entry is not None else {}, sort_keys=False)) or {}
    return normal_form({key: value for key, value in keys.items() if key != "n_timesteps"})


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
        return normal_form({**fields, "vec_env": options.get("vec_env"), "extra": spec.get("overrides") or {},
                            "eval_at_start": spec.get("eval_at_start")})  # fmt: skip
    base = legacy or Protocol()
    fields = {key: getattr(base, key) for key in FOLDER_FIELDS}
    fields.update(env_id=result["env"], extra=_row_extra(result["row"], base.extra), eval_at_start=True)
    fields.update({key: result[key] for key in ("final_episodes", "eval_envs") if key in result})
    # Bounded as a --config file (an alias bomb is refused, not expanded); a run of before config.yml: its budget is the
    # record's (an unreadable config.yml is left out elsewhere)
    with contextlib.suppress(ConfigError, TypeError, KeyError):
        fields["timesteps"] = read_run_config(folder / "config.yml")["hyperparams"]["n_timesteps"]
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
    return normal_form(fields)


def _row_extra(row: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The overrides of a protocol that ``row`` takes (all of them for a row the registry does not know)."""
    return accepted_overrides(row, extra) if row in registry.REGISTRY else dict(extra)


def protocol_fields(row: str, protocol: Protocol) -> dict[str, Any]:
    """What a run of ``row`` under ``protocol`` is made under, as :func:`run_fields` gives it."""
    fields = {key: getattr(protocol, key) for key in FOLDER_FIELDS}
    return normal_form({**fields, "extra": _row_extra(row, protocol.extra), "eval_at_start": True})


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
