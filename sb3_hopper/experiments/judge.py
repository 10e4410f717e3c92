"""The rules in one place: whether a file that a result rests on is what it claims.

:mod:`sb3_hopper.run` builds, trains and writes one run; this module judges what is on the disk, whoever wrote it.
Every rule of the experiments layer is a function here (docs/architecture.md, "Where each rule lives"):

* **identity**: a run's ``result.json`` and its ``spec`` record the row and seed of its folder, and no other folder
  of a results folder records the same, nor would once a call has trained its runs (:func:`identity_problem`,
  :func:`scan`, :func:`check_planned`);
* **protocol**: a run is reused only where what it was made under is what is asked (:func:`record_differences`, its
  spec of the types its writer gives it, :func:`spec_problem`; for a run of before that record,
  :func:`~sb3_hopper.experiments.folder.run_fields`; a stopped run, :func:`stopped_differences`), and a results
  folder is of one protocol, its record of a version this sb3-hopper reads (:func:`read_record`, :func:`record_protocol`,
  :func:`differences`, :func:`check_protocol_change`, :func:`made_under_another`);
* **entry**: the entry keys a run's ``config.yml`` records are those of its entry as it reads now
  (:func:`entry_changes`, :func:`entry_differences`), and those of its row's other runs in a table
  (:func:`_check_entries`);
* **whole files**: a run's ``result.json`` and ``evaluations.npz`` are whole and of the right types, its AUC its
  curve's (:func:`load_result`, :func:`read_run`, :func:`whole_work`); a curve is one (:func:`_curve_problem`, for a
  run and a checkpoint); every file is read bounded (its size, its nesting; a run's ``config.yml`` as a ``--config``
  file); a checkpoint is not taken at its word, its record is checked against its files (:func:`inspect_checkpoint`,
  :func:`resumable`);
* **no link out of the folder**: a results folder whose folders are symbolic links is refused, and so is a path that
  is not a results folder of ours, or a file where a folder of it belongs (:func:`check_links`, :func:`check_ours`,
  :func:`check_folders`, :func:`check_rebuildable`);
* **budgets reached**: a checkpoint is ``finished`` only at its run's budget, and a run has the steps its model has
  not trained left (:func:`inspect_checkpoint`, :func:`steps_left`);
* **statistics present**: a model of a run that normalizes its observations is not scored without its VecNormalize
  statistics (:func:`check_statistics`).

Some checks stay where the code they guard is: :func:`sb3_hopper.run.run` refuses to score its own weights without
their statistics, and to train over a checkpoint that its ``resume`` judge did not give it (it imports nothing of
this layer); :func:`sb3_hopper.callbacks.checkpoint.restore_model` checks what it loads (the seed, the
hyperparameters, the replay buffer's transitions). :func:`~sb3_hopper.experiments.protocol.check_protocol` checks a
user's arguments before anything is trained, and judges no file: it stays with the protocol.
"""

import csv
import json
import math
import os
import warnings
import zipfile
import zlib
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_hopper import registry
from sb3_hopper.callbacks import checkpoint
from sb3_hopper.callbacks.auc_eval import curve_auc
from sb3_hopper.callbacks.checkpoint import UNREADABLE, BrokenCheckpoint, CheckpointWarning
from sb3_hopper.common.checks import cut, shown
from sb3_hopper.common.config import ConfigError, read_run_config
from sb3_hopper.common.files import MAX_RECORD_BYTES, read_json
from sb3_hopper.configs import ZooEntry
from sb3_hopper.experiments.folder import (
    FINAL_EVALUATIONS,
    FOLDER_FIELDS,
    FOLDER_FORMAT,
    FOLDER_VERSION,
    KEPT,
    LOCK_FILE,
    RUN_FOLDER,
    WORK_FOLDER,
    FolderError,
    FolderRuns,
    normal_form,
    protocol_fields,
    run_fields,
    to_stderr,
    work_dir,
)
from sb3_hopper.experiments.protocol import Protocol, counted, result_row, run_spec
from sb3_hopper.run import RunSpec, load_spec_entry, spec_record

# Fields of a run's record that do not change what it measures: not compared when a run is reused
UNCOMPARED = ("log_interval", "diagnostics_freq", "checkpoint_freq", "trusted")


def record_differences(recorded: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """The fields in which a run's recorded spec differs from the one wanted (``UNCOMPARED`` and the device aside)."""
    differences = []
    for key in sorted(set(recorded) | set(wanted), key=str):
        if key in UNCOMPARED:
            continue
        old, new = recorded.get(key), wanted.get(key)
        if key == "options":  # typed garbage (not a mapping) is compared as it is: another spec
            old, new = ({k: v for k, v in value.items() if k != "device"} if isinstance(value, dict) else value
                        for value in (old or {}, new or {}))  # fmt: skip
        if old != new:
            differences.append(f"{key}: {shown(old)} -> {shown(new)}")
    return differences


def entry_changes(folder: Path, spec: RunSpec) -> dict[str, tuple[Any, Any]]:
    """
    The keys in which the entry a run was made with (its ``config.yml``'s ``hyperparams``) differs from the entry as it
    reads now, with the run's value and today's: a config file edited since the run, which its recorded spec (that
    names the entry, not its keys) misses. A run without ``config.yml`` (made before it was written) is not compared.

    :raises ConfigError: the run's ``config.yml`` is unreadable
    """
    path = folder / "config.yml"
    if not (path.exists() or path.is_symlink()):
        return {}
    recorded = read_run_config(path, "config.yml").get("hyperparams")  # bounded, as a --config file (ConfigError)
    if not isinstance(recorded, dict):
        raise ConfigError(f"config.yml is unreadable (its hyperparams are {shown(recorded)}, not a mapping)")
    entry = load_spec_entry(spec)
    # Through YAML as config.yml was written, so that a value compares as the record holds it
    wanted = yaml.safe_load(yaml.safe_dump(dict(entry.raw) if entry is not None else {}, sort_keys=False))
    return {
        key: (recorded.get(key), wanted.get(key))
        for key in sorted(set(recorded) | set(wanted), key=str)
        if key != "n_timesteps" and recorded.get(key) != wanted.get(key)
    }


def entry_differences(folder: Path, spec: RunSpec) -> list[str]:
    """:func:`entry_changes` as sentences (``entry key gamma: 0.5 -> 0.99``; an unreadable ``config.yml`` says so)."""
    try:
        changes = entry_changes(folder, spec)
    except ConfigError as error:
        return [str(error)]
    return [f"entry key {key}: {old!r} -> {new!r}" for key, (old, new) in changes.items()]


def _count(value: Any) -> bool:
    """Whether ``value`` is a count: an int >= 0, not a bool."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


# The longest duration a record may claim (a year): a run's training or evaluation seconds of more are a forgery or an
# edit, which result.json would carry on (its fps 0)
MAX_SECONDS = 365 * 24 * 3600


def _seconds(value: Any) -> bool:
    """Whether ``value`` is a duration: a finite number from 0 to ``MAX_SECONDS``, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value <= MAX_SECONDS


def _record_problem(manifest: dict[str, Any]) -> str | None:
    """What in a ``checkpoint.json`` is not of the type its writer gives it (typed garbage, an edit), or None."""
    evaluation = manifest.get("evaluation", {})
    resumed = manifest.get("resumed", [])
    if not _count(manifest.get("timesteps")):
        return f"timesteps={manifest.get('timesteps')!r} is no count of timesteps"
    if not isinstance(manifest.get("finished", False), bool):
        return f"finished={manifest.get('finished')!r} is no boolean"
    if not _seconds(manifest.get("train_seconds", 0.0)):
        return f"train_seconds={manifest.get('train_seconds')!r} is no duration (0 to {MAX_SECONDS} seconds)"
    if not (isinstance(resumed, list) and all(isinstance(entry, dict) for entry in resumed)):
        return f"resumed={resumed!r} is no list of resumptions"
    if not (isinstance(evaluation, dict) and _seconds(evaluation.get("eval_seconds", 0.0))):
        return f"evaluation={evaluation!r} is no evaluation state"
    return None


def trained_timesteps(checkpoint: Path) -> int:
    """
    The timesteps that a checkpoint's model trained, read from its ``model.zip``'s ``data`` entry (JSON: no model is
    loaded, nothing is unpickled).

    :raises BrokenCheckpoint: ``model.zip`` is missing, not a zip, or records no count
    """
    path = checkpoint / "model.zip"
    if not path.is_file():
        raise BrokenCheckpoint("model.zip is missing")
    try:
        with zipfile.ZipFile(path) as archive:
            size = archive.getinfo("data").file_size
            if size > MAX_RECORD_BYTES:  # SB3's data entry is a few kB: one of gigabytes would fill the memory
                raise ValueError(f"its data entry has {size} bytes")
            data = json.loads(archive.read("data"))
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile, zlib.error) as error:
        raise BrokenCheckpoint(f"model.zip is unreadable ({type(error).__name__}: {cut(str(error))})") from None
    except RecursionError:  # JSON nested deeper than Python's stack
        raise BrokenCheckpoint("model.zip is unreadable (its data entry is nested too deep: RecursionError)") from None
    steps = data.get("num_timesteps") if isinstance(data, dict) else None
    if not _count(steps):
        raise BrokenCheckpoint(f"model.zip records no count of timesteps ({steps!r})")
    return int(steps)  # type: ignore[arg-type]


def _curve_problem(arrays: dict[str, np.ndarray], trained: int, eval_freq: int = 0, eval_at_start: bool = False) -> str | None:
    """
    What makes ``arrays`` (an ``evaluations.npz``, or a checkpoint's ``evaluation.npz``) no evaluation curve of a run
    of ``trained`` timesteps, or None: its timesteps are counts (integers >= 0, finite), one an evaluation, in order,
    none past ``trained``; its returns (and episode lengths, where it has them) are real finite numbers, a row of
    them a timestep. With ``eval_freq`` (a checkpoint's), each multiple of it up to ``trained`` had its evaluation (at
    its first step at or past it), and ``eval_at_start`` one at 0. Every reader of a curve (a table, a resumed run)
    takes it only from here: ``int()`` of a NaN step or ``np.diff`` of strings never fails later.
    """
    if not {"timesteps", "results", *(["ep_lengths"] if eval_freq else [])} <= set(arrays):
        return "its arrays are not an evaluation curve's"
    timesteps, results = np.asarray(arrays["timesteps"]), np.asarray(arrays["results"])
    if eval_freq and len(timesteps) and (results.ndim != 2 or np.ndim(arrays["ep_lengths"]) != 2):
        return "its arrays are not an evaluation curve's"
    lengths = np.asarray(arrays["ep_lengths"]) if "ep_lengths" in arrays else None
    real = all(array.dtype.kind in "iuf" for array in (timesteps, results, *([lengths] if lengths is not None else [])))
    if not real or timesteps.ndim != 1 or results.ndim not in (1, 2) or len(results) != len(timesteps):
        return "it is not a curve (numeric timesteps and results, one row of returns a timestep)"
    if lengths is not None and (lengths.shape != results.shape if results.ndim == 2 else len(lengths) != len(results)):
        return "it is not a curve (its episode lengths are not one a return)"
    if not len(timesteps) and not eval_freq:  # a checkpoint before its first evaluation has none
        return "it is an empty curve"
    if not (np.all(np.isfinite(timesteps)) and np.all(timesteps >= 0) and np.all(timesteps == np.floor(timesteps))):
        return f"its timesteps {shown(timesteps.tolist())} are not counts of timesteps"
    if np.any(np.diff(timesteps) <= 0):
        return "its evaluations are not one a timestep, in order"
    if not np.all(np.isfinite(results)):
        return "it holds non-finite returns"
    if lengths is not None and not (np.all(np.isfinite(lengths)) and np.all(lengths == np.floor(lengths))):
        return "its episode lengths are not counts of steps"
    last = int(timesteps[-1]) if len(timesteps) else None
    if last is not None and last > trained:
        return f"its evaluations end at {last}, past {'model.zip' if eval_freq else 'the run'}'s {trained} timesteps"
    if not eval_freq:
        return None
    due = trained // eval_freq * eval_freq  # the last multiple of eval_freq that the model trained to
    if due > 0 and (last is None or last < due):
        return f"its evaluations end at {last}, where model.zip's {trained} timesteps had one at {due}"
    if eval_at_start and (last is None or int(timesteps[0]) != 0):
        return "it has no evaluation at the start"
    if {"probe_observations", "probe_actions"} & set(arrays):  # the best model's actions, checked after its load
        probe = [np.asarray(arrays.get(name)) for name in ("probe_observations", "probe_actions")]
        if not all(array.dtype.kind in "iuf" and array.ndim >= 1 and np.all(np.isfinite(array)) for array in probe) or (
            len(probe[0]) != len(probe[1])
        ):
            return "its probe of the best model is not a probe's (finite observations and actions, one an observation)"
    return None


def _csv_problem(path: Path) -> str | None:
    """What makes a checkpoint's ``diagnostics.csv`` / ``train_log.csv`` unreadable as their callbacks restore them."""
    try:
        with open(path, newline="") as file:
            for row in csv.DictReader(file):
                for key, value in row.items():
                    if key is None or value is None:  # a row cut short, or longer than the header
                        return "a row is cut short"
                    if value != "":
                        int(value) if key == "timesteps" else float(value)
    except (OSError, ValueError, csv.Error) as error:
        return f"{type(error).__name__}: {error}"
    return None


def inspect_checkpoint(
    checkpoint: Path, manifest: dict[str, Any], budget: int | None, eval_freq: int, eval_at_start: bool, off_policy: bool
) -> dict[str, Any]:
    """
    A checkpoint's record as its files show it, from cheap reads (the JSON of ``model.zip``, ``evaluation.npz``, the
    CRC of ``best_model.zip``; no model is loaded): ``timesteps`` is what its model trained, ``finished`` only where
    that is the budget; a record that says more is corrected, with a :class:`CheckpointWarning` naming the file and
    the numbers. :func:`~sb3_hopper.callbacks.checkpoint.restore_model` checks the rest as it loads.

    :param checkpoint: the checkpoint's folder
    :param manifest: its ``checkpoint.json``
    :param budget: the run's timesteps (None: not checked)
    :param eval_freq: the run's timesteps between evaluations (0: none, and no ``evaluation.npz``)
    :param eval_at_start: whether the run evaluated before training
    :param off_policy: whether the model has a replay buffer
    :raises BrokenCheckpoint: a file is missing, unreadable or of another moment, or the record is typed garbage
    """
    problem = _record_problem(manifest)
    if problem is not None:
        raise BrokenCheckpoint(f"checkpoint.json: {problem}")
    trained = trained_timesteps(checkpoint)
    record = {**manifest, "finished": bool(manifest.get("finished", False))}
    claims = []
    if manifest["timesteps"] != trained:
        claims.append(f"{manifest['timesteps']} timesteps trained")
        record["timesteps"] = trained
    if record["finished"] and budget is not None and trained < budget:
        claims.append("the run finished")
        record["finished"] = False
    if claims:
        warnings.warn(
            f"{checkpoint / 'checkpoint.json'} says {' and '.join(claims)}, but its model.zip has trained {trained} "
            f"timesteps of the budget's {budget}: the run goes on from {trained}",
            CheckpointWarning,
            stacklevel=2,
        )
    if eval_freq > 0:
        try:
            with np.load(checkpoint / "evaluation.npz", allow_pickle=False) as loaded:
                arrays = {name: loaded[name] for name in loaded.files}
        except FileNotFoundError:
            raise BrokenCheckpoint("evaluation.npz is missing") from None
        except UNREADABLE as error:
            raise BrokenCheckpoint(f"evaluation.npz is unreadable ({type(error).__name__}: {error})") from None
        problem = _curve_problem(arrays, trained, eval_freq, eval_at_start)
        if problem is not None:
            raise BrokenCheckpoint(f"evaluation.npz: {problem}")
        # An evaluation with a mean above -inf saved the best model (AUCEvalCallback): the run scores it at its end
        if any(float(np.mean(row)) > -np.inf for row in arrays["results"]):
            if not (checkpoint / "best_model.zip").is_file():
                raise BrokenCheckpoint("best_model.zip is missing, where evaluation.npz has evaluated")
            try:
                with zipfile.ZipFile(checkpoint / "best_model.zip") as archive:
                    # A zip cut short can open as the zip inside it (policy.pth is one): an SB3 zip has its entries
                    if not {"data", "policy.pth"} <= set(archive.namelist()):
                        raise BrokenCheckpoint("best_model.zip is cut short or no SB3 model (no data, policy.pth)")
                    damaged = archive.testzip()
            except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as error:
                raise BrokenCheckpoint(f"best_model.zip is unreadable ({type(error).__name__}: {error})") from None
            if damaged is not None:
                raise BrokenCheckpoint(f"best_model.zip is damaged (its {damaged} fails its CRC)")
    for name in ("diagnostics.csv", "train_log.csv"):
        problem = _csv_problem(checkpoint / name) if (checkpoint / name).is_file() else None
        if problem is not None:
            raise BrokenCheckpoint(f"{name} is unreadable ({problem})")
    # A SAC resumed with an empty replay buffer is not the same run: its updates would sample the transitions made after
    # the checkpoint alone, its learning_starts long past, and its table would be quoted as the report's SAC. There is
    # no reason to go on: the checkpoint is broken, and the run starts again from the last whole state
    if off_policy and (budget is None or trained < budget) and not (checkpoint / "replay_buffer.pkl").is_file():
        raise BrokenCheckpoint("replay_buffer.pkl is missing: resumed with an empty buffer, the run would not be the same")
    return record


def broken_record(problem: str) -> dict[str, Any]:
    """The record that :func:`resumable` gives a broken checkpoint: nothing trained, ``broken`` saying why."""
    return {"timesteps": 0, "finished": False, "broken": problem}


def resumable(folder: Path, spec: RunSpec) -> tuple[Path, dict[str, Any]] | None:
    """
    The run folder's last checkpoint and its record (:mod:`sb3_hopper.callbacks.checkpoint`), where it is one of this
    spec's run, made under the same spec and entry; None where the folder holds none or one of another run.

    The record is taken at its files' word, not its own (:func:`inspect_checkpoint`, from cheap reads: no model is
    loaded): ``timesteps`` are those its ``model.zip`` trained, ``finished`` only at the budget (a record that says
    more is corrected, with a warning). A checkpoint that cannot be resumed from (a file missing, unreadable or of
    another moment, an unreadable ``checkpoint.json``) comes with ``broken`` (what is wrong), ``timesteps`` 0 and
    ``finished`` False: :func:`sb3_hopper.run.run` sets it aside and starts again from the last whole state. This is
    the ``resume`` judge that every caller of :func:`~sb3_hopper.run.run` that resumes gives it.
    """
    found = checkpoint.find(folder)
    if found is None:
        return None
    manifest = checkpoint.read(found)
    if manifest is None:
        what = "checkpoint.json is missing, unreadable or not a checkpoint's"
        return found, broken_record(what if found.is_dir() else f"{found.name} is a file, not a checkpoint's folder")
    if stopped_differences(folder, spec):
        return None
    entry = load_spec_entry(spec)
    budget = spec.timesteps or (entry.n_timesteps if entry is not None else None)
    off_policy = issubclass(spec.record.algo_class, OffPolicyAlgorithm)
    try:
        return found, inspect_checkpoint(found, manifest, budget, spec.eval_freq, spec.eval_at_start, off_policy)
    except BrokenCheckpoint as problem:
        return found, broken_record(str(problem))


def stopped_differences(folder: Path, spec: RunSpec) -> list[str]:
    """How the run stopped in ``folder`` differs from the run of ``spec``, as sentences: the fields of its last
    checkpoint's recorded spec (:func:`record_differences`; typed garbage there is of no run's spec), then the keys of
    its ``config.yml`` (:func:`entry_differences`). Empty where it is this spec's run, or where its checkpoint is no
    checkpoint (unreadable: broken, to be set aside by the run, not another run's)."""
    found = checkpoint.find(folder)
    manifest = checkpoint.read(found) if found is not None else None
    if manifest is None:
        return []
    recorded = manifest.get("spec")
    recorded = recorded if isinstance(recorded, dict) else {}  # typed garbage: no spec, of no run
    return record_differences(recorded, spec_record(spec)) or entry_differences(folder, spec)


def steps_left(out: Path, row: str, seed: int, protocol: Protocol) -> int:
    """The training steps a run of (row, seed) still needs: none for a whole run left in its temporary folder or one
    whose checkpoint ends its training (``finished``: its final evaluation is left), the rest of the budget from a
    checkpoint it resumes from (:func:`resumable`; an on-policy run ends its last rollout, up to a rollout more), else
    the whole budget."""
    if whole_work(out, row, seed, protocol) is not None:
        return 0
    found = resumable(work_dir(out, row, seed, protocol), run_spec(row, seed, protocol))
    if found is None:
        return protocol.timesteps
    _, manifest = found
    return 0 if manifest.get("finished") else max(0, protocol.timesteps - int(manifest.get("timesteps", 0)))


# Why a run that records its spec (made since config.yml is written) and has no config.yml is not counted
MISSING_CONFIG = "its config.yml is missing (the run was made after it was written): its entry cannot be checked"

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


def _name(value: Any) -> bool:
    return isinstance(value, str)


def _counts_from(low: int, none: bool = False) -> Callable[[Any], bool]:
    """A check of an integer >= ``low`` (or None, with ``none``)."""
    return lambda value: (none and value is None) or (_integer(value) and value >= low)


def _run_options(value: Any) -> bool:
    """Whether ``value`` is a run's options as spec_record writes them (RunOptions' fields)."""
    if not (isinstance(value, dict) and all(isinstance(key, str) for key in value)):
        return False
    named = all(isinstance(value.get(key, ""), str) for key in ("vec_env", "engine", "device"))
    return named and _counts_from(1, none=True)(value.get("num_threads"))


# The types of a run's spec as spec_record writes them (RunSpec's fields as JSON): a field of another type is typed
# garbage, which no compare should meet (a string's .items()); a field the record lacks is compared as missing
_SPEC_TYPES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "algo": (_name, "a string"),
    "env_id": (_name, "a string"),
    "config": (lambda value: value is None or _name(value), "a string or null"),
    "seed": (_counts_from(0), "an integer >= 0"),
    "timesteps": (_counts_from(1, none=True), "an integer >= 1 or null"),
    "overrides": (lambda value: isinstance(value, dict), "a mapping"),
    "options": (_run_options, "a mapping of run options"),
    "eval_freq": (_counts_from(0), "an integer >= 0"),
    "eval_episodes": (_counts_from(1), "an integer >= 1"),
    "eval_at_start": (lambda value: isinstance(value, bool), "a boolean"),
    "final_episodes": (_counts_from(1), "an integer >= 1"),
    "eval_envs": (_counts_from(1), "an integer >= 1"),
    "log_interval": (_counts_from(1, none=True), "an integer >= 1 or null"),
    "diagnostics_freq": (_counts_from(0), "an integer >= 0"),
    "checkpoint_freq": (_counts_from(0), "an integer >= 0"),
    "trusted": (lambda value: isinstance(value, list) and all(_name(name) for name in value), "a list of names"),
}


def spec_problem(spec: dict[str, Any]) -> str | None:
    """What in a run's recorded spec (``result.json``'s, a checkpoint's) is not of the type its writer gives it, or
    None: such a run was made under no spec this sb3-hopper writes."""
    for key, (right, expected) in _SPEC_TYPES.items():
        if key in spec and not right(spec[key]):
            return f"its spec's {key} is {shown(spec[key])}: expected {expected}"
    return None


def load_result(folder: Path) -> tuple[dict[str, Any] | None, str | None]:
    """
    A finished run's result, or None and what is wrong with the folder, naming the file: a file unreadable (nested too
    deep, not a regular file too), a value of the wrong type (its spec's too: :func:`spec_problem`), no curve of the
    run (:func:`_curve_problem`), an AUC that is not its curve's. What the table shows of the curve (``final``,
    ``kept``, ``best_eval_at``) is computed from it, and so is the AUC, which ``result.json`` must give to float
    rounding (it is written from the same curve: a forged one is no run's).
    """
    try:
        result = read_json(folder / "result.json")
    except (OSError, ValueError) as error:
        return None, f"result.json is unreadable ({type(error).__name__}: {cut(str(error))})"
    if not isinstance(result, dict):
        return None, f"result.json is {type(result).__name__}, not a mapping"
    missing = [key for key, _, _ in REQUIRED_KEYS if key not in result]
    if missing:
        return None, f"result.json lacks {', '.join(missing)}"
    for key, right, expected in (*REQUIRED_KEYS, *OPTIONAL_KEYS):
        if key in result and not right(result[key]):
            return None, f"result.json's {key} is {shown(result[key])}: expected {expected}"
    problem = spec_problem(result.get("spec") or {})
    if problem is not None:
        return None, f"result.json: {problem} (made under no spec of this sb3-hopper's)"
    try:
        with np.load(folder / "evaluations.npz", allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files if name in ("timesteps", "results", "ep_lengths")}
    except UNREADABLE as error:
        return None, f"evaluations.npz is unreadable ({type(error).__name__})"
    problem = _curve_problem(arrays, result["timesteps"])
    if problem is None and not arrays["results"].size:
        problem = "it is an empty curve"
    if problem is not None:
        return None, f"evaluations.npz: {problem}"
    timesteps, results = arrays["timesteps"], arrays["results"]
    means = results.reshape(len(results), -1).mean(axis=1)
    # As AUCEvalCallback computes it, from the curve it wrote (curve_auc of the mean returns)
    with np.errstate(all="ignore"):
        auc = curve_auc(timesteps, means)
    for key, value in zip(("auc", "auc_normalized"), auc, strict=True):
        if not (math.isfinite(value) and math.isclose(result[key], value, rel_tol=1e-9, abs_tol=1e-9)):
            mine = f"its curve gives {value:.6g}"
            return None, f"result.json's {key} {shown(result[key])} does not match its evaluations.npz ({mine})"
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
    if not (path.exists() or path.is_symlink()):
        return None
    try:
        record = read_json(path)  # bounded: a FIFO, a folder or a nesting too deep is said so
    except (OSError, ValueError) as error:
        raise FolderError(f"{path} is unreadable ({type(error).__name__}: {cut(str(error))})") from None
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
        if normal_form(getattr(folder, key)) != normal_form(getattr(wanted, key))
    ]


def check_protocol_change(out: Path, folder: Protocol | None, protocol: Protocol, redo: bool) -> list[str]:
    """
    How ``protocol`` differs from the folder's protocol (``folder``; None: a new folder), as sentences.

    :raises FolderError: it differs, and not ``redo`` (``reproduce`` says it as a ReproduceError)
    """
    changed = differences(folder, protocol) if folder is not None else []
    if changed and not redo:
        raise FolderError(
            f"{out} is a results folder of another protocol than this call's: {'; '.join(changed)}. Give the "
            "folder's, another --out, or --redo to make it a folder of this protocol (its runs made under another "
            "move to superseded/)"
        )
    return changed


def made_under_another(out: Path, protocol: Protocol, legacy: Protocol | None, asked: set[Path]) -> list[Path]:
    """The run folders of ``out`` outside ``asked`` whose runs were not made under ``protocol``."""
    others = []
    for folder in sorted((out / "runs").glob("*/seed*")) if (out / "runs").is_dir() else []:
        if folder in asked or not folder.is_dir():
            continue
        result, _ = load_result(folder)
        if result is None or run_fields(result, folder, legacy) != protocol_fields(result["row"], protocol):
            others.append(folder)
    return others


def check_ours(out: Path) -> dict[str, Any] | None:
    """
    The record of ``out`` when it is a results folder of ours; None when it is new (absent or empty).

    :raises FolderError: ``out`` is a file, or a folder with files and no record (it names what is there)
    """
    if out.exists() and not out.is_dir():
        raise FolderError(f"--out {out} is a file: give a folder (new, empty, or a results folder of reproduce)")
    record = read_record(out)
    check_links(out)
    check_folders(out)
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


def _no_folder(path: Path) -> bool:
    """Whether ``path`` is something other than a folder (a file, a FIFO; a link is :func:`check_links`' to refuse)."""
    return not path.is_symlink() and path.exists() and not path.is_dir()


def check_folders(out: Path, rows: Sequence[str] = ()) -> None:
    """
    Refuse a results folder where a folder that ``reproduce`` writes into is something else (a user's file of that
    name): ``runs/``, ``superseded/``, a temporary run folder ``runs/ROW/.seedS.tmp`` and, of ``rows`` (those a call
    trains), ``runs/ROW``. Nothing there is removed or written: the message names the path and what to do.

    :raises FolderError: naming the first such path
    """
    runs = out / "runs"
    found: list[tuple[Path, str]] = [
        (runs, "the folder of the results folder's runs"),
        (out / "superseded", "the folder that runs are moved aside into"),
        *((runs / row, f"the folder of the runs of {row}") for row in rows),
    ]
    if runs.is_dir() and not runs.is_symlink():
        for row in sorted(runs.iterdir()):
            if row.is_dir() and not row.is_symlink():
                found += [(path, "the folder a run is written into, renamed seedS once whole")
                          for path in sorted(row.iterdir()) if WORK_FOLDER.fullmatch(path.name)]  # fmt: skip
    for path, what in found:
        if _no_folder(path):
            raise FolderError(
                f"{path} is a file where reproduce needs a folder ({what}): nothing there is read or removed; move it "
                "away, then run the same command again"
            )


def check_planned(out: Path, planned: Sequence[tuple[str, int]]) -> None:
    """
    Refuse a call that would train a run that a folder of ``out`` already records under another name (``seed1``
    renamed ``seed7``): trained, the two would record one run, and the table that follows would count neither.
    ``planned`` are the (row as results record it, seed) of the runs the call trains.

    :raises FolderError: naming the folder, the run and where the call would train it (before anything is trained)
    """
    wanted = set(planned)
    for folder in sorted((out / "runs").glob("*/seed*")) if (out / "runs").is_dir() else []:
        if not (RUN_FOLDER.fullmatch(folder.name) and folder.is_dir()):
            continue
        result, _ = load_result(folder)
        if result is None or (result["row"], result["seed"]) not in wanted:
            continue
        target = out / "runs" / result["row"] / f"seed{result['seed']}"
        if folder != target:
            raise FolderError(
                f"{folder.relative_to(out)} records the run {result['row']} seed {result['seed']}, which this call "
                f"would train into {target.relative_to(out)}: move it back there (it is reused where it is whole and "
                "of this protocol) or out of runs/, then run the same command again"
            )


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
    if not (path.exists() or path.is_symlink()):
        return None, (MISSING_CONFIG if run.get("spec") else None)
    try:
        hyperparams = read_run_config(path, "config.yml")["hyperparams"]  # bounded, as a --config file
        if not (isinstance(hyperparams, dict) and all(isinstance(key, str) for key in hyperparams)):
            raise TypeError
        return normal_form({key: value for key, value in hyperparams.items() if key != "n_timesteps"}), None
    except ConfigError as error:
        return None, str(error)
    except (TypeError, KeyError, ValueError) as error:
        return None, f"config.yml is not a run's record ({type(error).__name__})"


def whole_work(out: Path, row: str, seed: int, protocol: Protocol) -> dict[str, Any] | None:
    """The result of a whole run of (row, seed) left in its temporary folder (its process stopped between its
    ``result.json`` and the rename), where it is of this row, seed, spec and entry; else None."""
    work = work_dir(out, row, seed, protocol)
    if not (work / "result.json").is_file():
        return None
    result, _, differences_ = read_run(work, row, seed, protocol)
    # One of before result.json recorded its spec is no run of this code's (legacy=None would guess its protocol)
    return result if result is not None and result.get("spec") and not differences_ else None


def read_run(
    folder: Path, row: str, seed: int, protocol: Protocol, legacy: Protocol | None = None
) -> tuple[dict[str, Any] | None, str | None, list[str]]:
    """
    A run folder read as the run of (row, seed) under ``protocol``, the one test of
    :func:`~sb3_hopper.experiments.reproduce.survey` (a run folder) and :func:`whole_work` (a temporary one): its
    result, what makes it no whole run of that identity (an unreadable or incomplete ``result.json``, another row or
    seed, a recorded spec without its ``config.yml``), and how it differs from this call's run (its recorded spec, else
    for a run of before that record what it recorded itself and ``legacy``, the folder's protocol; then its entry's
    keys). A run is reused where it has no differences.

    :return: (result, None, differences), or (None, problem, []) where it is no whole run of (row, seed)
    """
    result, problem = load_result(folder)
    if result is not None:
        problem = identity_problem(result, result_row(row, protocol), seed)
        if problem is None and result.get("spec") and not (folder / "config.yml").is_file():
            problem = MISSING_CONFIG
    if result is None or problem is not None:
        return None, problem, []
    spec = run_spec(row, seed, protocol)
    if result.get("spec"):
        differences_ = record_differences(result["spec"], spec_record(spec))
    else:  # made before result.json recorded its spec: what it recorded itself, the folder's record the rest
        made, wanted = run_fields(result, folder, legacy), protocol_fields(result_row(row, protocol), protocol)
        differences_ = [f"{key}: {made.get(key)!r} -> {value!r}" for key, value in wanted.items()
                        if made.get(key) != value]  # fmt: skip
    return result, None, differences_ or entry_differences(folder, spec)


def scan(out: Path, warn: Callable[[str], None] = to_stderr) -> FolderRuns:
    """
    The runs a table of ``out`` counts and those it leaves out, each left out named through ``warn``. A table counts a
    run only when:

    * its folder is of the layout ``runs/ROW/seedS`` (``seed0.bak``, ``seed0 (copy)``, ``seed00`` are never counted);
    * its files are whole and of the right types (:func:`load_result`);
    * its identity, the row and seed its ``result.json`` and ``spec`` record, is its folder's, and no other folder
      records the same identity (two such folders are an error that names both);
    * the protocol it was made under (its own ``spec``; for a run of before that record, the folder's record with what
      the run recorded itself: env, budget, episodes) is the folder's;
    * the entry keys its ``config.yml`` records are those of its row's other runs (the record's, where it has them).

    Every run left out is named, with the reason, on stderr and in ``table.md``. The table's header is derived from the
    runs it counts, never from ``protocol.json`` alone: an edited record can make a table leave runs out, not relabel
    them. A folder whose ``runs/``, row, run or ``superseded/`` folder is a symbolic link is refused
    (:func:`check_links`).

    :raises FileNotFoundError: ``out`` has no ``runs`` folder
    :raises FolderError: the record is unreadable, or two run folders record one identity (it names both)
    """
    if _no_folder(out / "runs"):
        raise FolderError(f"{out / 'runs'} is a file, where a results folder keeps its runs: give a results folder of "
                          "reproduce, or move the file away")  # fmt: skip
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


def statistics_of(model_path: Path) -> Path:
    """The VecNormalize statistics saved with the weights of ``model_path`` (AUCEvalCallback saves the best weights'
    beside them as ``best_model_vecnormalize.pkl``; a run's final weights have ``vecnormalize.pkl``)."""
    name = "best_model_vecnormalize.pkl" if model_path.name == "best_model.zip" else "vecnormalize.pkl"
    return model_path.parent / name


def normalizes(entry: ZooEntry) -> bool:
    """Whether the run of ``entry`` normalizes its observations (its ``normalize``, as its config.yml records it): its
    models then act on observations normalised by the VecNormalize statistics saved beside them."""
    return entry.normalize is not None and bool(entry.normalize.get("norm_obs", True))


def check_statistics(
    command: str,
    entry: ZooEntry,
    model_path: Path,
    statistics: Path,
    raw_observations: bool,
    warn: Callable[[str], None] = to_stderr,
) -> bool:
    """
    Check that the model ``model_path`` of a run that normalizes its observations has its ``statistics``: scored or
    rendered without them, it would act on raw observations and get another return than its own, without a word. With
    ``raw_observations`` (``--raw-observations``) that is asked for on purpose: a warning line through ``warn`` says so.
    A run that does not normalize needs no statistics.

    :param command: the command that scores the model (``evaluate``, ``record``), for the messages
    :param entry: the run's entry, as its ``config.yml`` records it
    :param model_path: the model's ``.zip``
    :param statistics: the statistics saved with it (:func:`statistics_of`)
    :param raw_observations: whether raw observations are asked for on purpose
    :param warn: where the warning line of ``raw_observations`` goes (``sb3-hopper``: stderr)

    :return: whether the model is scored on raw observations that its run normalizes
    :raises ConfigError: the statistics file is missing (one line naming it and its model)
    """
    if not normalizes(entry):
        return False
    if raw_observations:
        done = "rendered and scored" if command == "record" else "scored"
        warn(
            f"sb3-hopper {command}: warning: --raw-observations: {model_path} is {done} on raw observations, not on "
            f"those normalised by the VecNormalize statistics it was trained with ({statistics}): not the run's score"
        )
        return True
    if not statistics.is_file():
        raise ConfigError(
            f"{str(statistics)!r} is missing: it holds the VecNormalize statistics of {str(model_path)!r}, whose run "
            "normalizes its observations (config.yml: normalize), and without them the model would be scored on raw "
            "observations, not its own: put the file back, or give --raw-observations to score it so on purpose"
        )
    return False
