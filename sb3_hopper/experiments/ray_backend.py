"""``sb3-hopper reproduce --backend ray``: every (row, seed) run as a Ray task, into the local backend's folder layout.

Each task calls ``train_run``, which trains in a temporary folder beside the run's final one and
renames it into place when the run is whole: a killed node or a retried task never leaves a
half-written result, and a rerun after a failure only runs what is missing (``plan``). The results
folder must be a path every node reads and writes at the same place (a shared filesystem).
"""

import os
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from sb3_hopper import registry
from sb3_hopper.common.extras import install_command, require
from sb3_hopper.experiments.protocol import Protocol, check_protocol, counted
from sb3_hopper.experiments.reproduce import finish, folder_lock, start, train_run
from sb3_hopper.registry import SAC

RAY_INSTALL = install_command("ray")


def _import_ray() -> Any:
    return require("ray", "ray", "--backend ray")


def _run(run_fn: Callable[..., dict[str, Any]], row: str, seed: int, protocol: Protocol, out: str) -> dict[str, Any]:
    """A Ray task's body: one run (its exceptions go back to Ray, which retries them)."""
    return run_fn(row, seed, protocol, Path(out))


def reproduce_ray(
    protocol: Protocol,
    out: Path,
    address: str | None = None,
    num_cpus: int | None = None,
    sac_gpus: float = 0.0,
    max_retries: int = 2,
    echo: Callable[[str], None] = print,
    run_fn: Callable[..., dict[str, Any]] = train_run,
    redo: bool = False,
) -> list[dict[str, Any]]:
    """
    Run every missing (row, seed) of ``protocol`` as a Ray task, then write the table and figure as the local backend does.

    :param protocol: what to run
    :param out: the results folder; on a cluster, a path every node reaches (a shared filesystem)
    :param address: a running cluster (``ray start --head`` prints it; ``"auto"`` finds a local one);
        None starts a Ray instance on this machine, limited to ``num_cpus``
    :param num_cpus: CPUs of the local instance (default: the machine's); ignored with ``address``
    :param sac_gpus: GPUs each SAC task asks for (0: CPU only); its model then trains on ``"cuda"``
    :param max_retries: how many times a failed task (an exception, or its worker or node lost) is retried
    :param echo: where the lines of the report go
    :param run_fn: the body of a task, ``train_run`` (tests give a failing one)
    :param redo: train again the runs made under another protocol (they move to ``OUT/superseded/``), as the local
        backend's ``redo``
    :return: the results of the runs (finished earlier ones included); failures have an ``error`` key
    """
    if max_retries < 0:
        raise ValueError(f"max_retries={max_retries!r} is invalid: expected an integer >= 0")
    if sac_gpus < 0:
        raise ValueError(f"sac_gpus={sac_gpus!r} is invalid: expected a number >= 0")
    check_protocol(protocol)
    ray = _import_ray()
    out = out.resolve()
    with folder_lock(out):
        return _run_tasks(ray, protocol, out, address, num_cpus, sac_gpus, max_retries, echo, run_fn, redo)


def _run_tasks(
    ray: Any,
    protocol: Protocol,
    out: Path,
    address: str | None,
    num_cpus: int | None,
    sac_gpus: float,
    max_retries: int,
    echo: Callable[[str], None],
    run_fn: Callable[..., dict[str, Any]],
    redo: bool,
) -> list[dict[str, Any]]:
    """The body of :func:`reproduce_ray`, with the folder locked."""
    todo, results = start(protocol, out, redo, echo)
    if not todo:
        echo(f"{counted(len(results), 'run')} already there, none to run")
        return finish(out, results, echo)

    started_here = not ray.is_initialized()
    if started_here:
        if address is None:
            ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    resources = ray.cluster_resources()
    echo(
        f"{counted(len(results), 'run')} already there, {len(todo)} to run on Ray "
        f"({resources.get('CPU', 0):.0f} CPUs, {resources.get('GPU', 0):.0f} GPUs)"
    )
    task = ray.remote(_run)
    refs: dict[Any, tuple[str, int]] = {}
    for row, seed in todo:
        sac = registry.REGISTRY[row].family == SAC
        run_protocol = protocol
        if sac and sac_gpus > 0:
            run_protocol = replace(protocol, device="cuda")
        options = dict(num_cpus=1, num_gpus=sac_gpus if sac else 0, max_retries=max_retries, retry_exceptions=True)
        refs[task.options(**options).remote(run_fn, row, seed, run_protocol, str(out))] = (row, seed)

    from tqdm.auto import tqdm

    bar = tqdm(total=len(todo), desc="runs", unit="run", disable=not sys.stderr.isatty())
    pending = list(refs)
    failed = 0
    last = ""
    try:
        while pending:
            finished, pending = ray.wait(pending, num_returns=1, timeout=2.0)
            for ref in finished:
                row, seed = refs[ref]
                try:
                    result = ray.get(ref)
                    last = f"; last: {row} seed {seed} {result['performance']:.0f}"
                except Exception as error:  # retries exhausted: reported, the others go on
                    result = {"row": row, "seed": seed, "error": f"{type(error).__name__}: {error}"}
                    failed += 1
                results.append(result)
                bar.update()
            # Ray queues what the cluster cannot start yet: "not done" counts running and queued tasks
            bar.set_postfix_str(f"not done {len(pending)}, failed {failed}{last}")
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        echo(f"cancelled {counted(len(pending), 'run')}; finished runs are kept, a rerun does the others")
        raise
    finally:
        bar.close()
        if started_here:
            ray.shutdown()
    return finish(out, results, echo)
