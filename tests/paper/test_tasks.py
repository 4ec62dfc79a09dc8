"""Work items give the same results, in item order, in-process and on a real two-worker cluster."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from kalman.errors import ParameterError
from kalman.runtime.tasks import chunk_seeds, parse_scheduler, progress_bar, run_tasks


def _free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def dask_cluster(workers: int = 2, *, cwd: Path | None = None) -> Iterator[str]:
    """Start a scheduler and ``workers`` single-threaded workers; yield the scheduler address.

    The processes are this interpreter's ``python -m dask scheduler`` and
    ``python -m dask worker``; they are terminated (and waited for) on exit.
    """
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    # the workers import the installed kalman (PYTHONSAFEPATH, see conftest) and this test
    # module as tests.test_tasks, through a folder that holds only a link to tests/
    import tempfile

    links = Path(tempfile.mkdtemp(prefix="kalman-test-path-"))
    (links / "tests").symlink_to(Path(__file__).resolve().parents[1], target_is_directory=True)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(links), env.get("PYTHONPATH", "")]))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": cwd}
    dask = [sys.executable, "-m", "dask"]
    processes = [
        subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            **quiet,
        )  # fmt: skip
    ]
    try:
        processes += [
            subprocess.Popen(
                [
                    *dask,
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                    "--name",
                    f"test-worker-{k}",
                ],
                **quiet,
            )  # fmt: skip
            for k in range(workers)
        ]
        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(workers, timeout=max(deadline - time.monotonic(), 1))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        yield address
    finally:
        # the workers first, then the scheduler: a worker stopped while its scheduler goes away
        # waits for it (8 s on a loaded machine, against 0.8 s for the whole cluster this way)
        _stop(processes[1:])
        _stop(processes[:1])
        shutil.rmtree(links, ignore_errors=True)


def _stop(processes: list[subprocess.Popen]) -> None:
    """Terminate ``processes`` and wait for each (killed if it has not exited in 30 s)."""
    for p in processes:
        p.terminate()
    for p in processes:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture(scope="module")
def cluster_address() -> Iterator[str]:
    """The address of a two-worker cluster shared by the tests of this module."""
    pytest.importorskip("distributed", reason="dask.distributed is not installed (extra 'dask')")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests/
    with dask_cluster(2) as address:
        yield address


def _draws(item: tuple[int, int]) -> tuple[int, bytes]:
    """Chunk ``k``: sleep so that later chunks finish first, then draw from its own seed."""
    k, seed = item
    time.sleep(0.02 * (5 - k % 6))
    return k, np.random.default_rng(seed).standard_normal(64).tobytes()


def test_chunk_seeds_are_a_function_of_the_run_seed():
    """Same seed gives the same chunk seeds; another seed gives others; all distinct."""
    assert chunk_seeds(20210527, 8) == chunk_seeds(20210527, 8)
    assert chunk_seeds(20210527, 8) != chunk_seeds(20210528, 8)
    assert len(set(chunk_seeds(3, 50))) == 50
    assert chunk_seeds(3, 5) == chunk_seeds(3, 50)[:5]  # a prefix: chunks do not depend on count


@pytest.mark.parametrize(
    ("text", "match"),
    [("tcp://host", "tcp://HOST:PORT"), ("localhost:8786", "tcp://HOST:PORT"),
     ("tcp://h:99999", "tcp://HOST:PORT"), ("cluster", "got 'cluster'")],
)  # fmt: skip
def test_bad_scheduler_is_refused(text, match):
    """A --scheduler value that is not 'local' or tcp://HOST:PORT is one clear error."""
    with pytest.raises(ParameterError, match=match):
        parse_scheduler(text)


def test_progress_bar_is_silent_off_a_terminal():
    """The tqdm bar writes nothing to a stream that is not a terminal."""
    stream = io.StringIO()
    bar = progress_bar(3, "toy", stream)
    for _ in range(3):
        bar.update(1)
    bar.close()
    assert stream.getvalue() == ""


@pytest.mark.slow
def test_local_cluster_closes_cleanly(tmp_path):
    """--scheduler local: results in order, and its workers exit on their own when the run ends
    (no process killed with a 'still alive' warning). Run in a fresh process, as the CLI runs."""
    pytest.importorskip("distributed", reason="dask.distributed is not installed (extra 'dask')")
    script = (
        "import operator\n"
        "from kalman.runtime.tasks import run_tasks\n"
        "if __name__ == '__main__':\n"
        "    run = run_tasks(operator.neg, range(6), scheduler='local')\n"
        "    print(run.results, len(run.workers) > 0)\n"
    )
    (tmp_path / "local.py").write_text(script, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, str(tmp_path / "local.py")], cwd=tmp_path, capture_output=True,
        text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "(0, -1, -2, -3, -4, -5) True"
    assert "still alive" not in done.stderr and "killing" not in done.stderr


def test_in_process_results_come_in_item_order():
    """Without a scheduler the items run here, in order, and no worker is named."""
    run = run_tasks(_draws, [(k, s) for k, s in enumerate(chunk_seeds(7, 6))])
    assert [k for k, _ in run.results] == list(range(6)) and run.workers == ()


@pytest.mark.slow
def test_two_worker_cluster_is_byte_identical_to_in_process(cluster_address):
    """On a real scheduler with two workers (127.0.0.1) the results equal the serial ones."""
    items = [(k, s) for k, s in enumerate(chunk_seeds(20210527, 12))]
    serial = run_tasks(_draws, items)
    remote = run_tasks(_draws, items, scheduler=cluster_address)
    assert remote.results == serial.results
    assert len(remote.workers) == 2  # both workers ran items
    shifted = run_tasks(_draws, [(k, s + 1) for k, s in items])
    assert shifted.results != serial.results  # the comparison can fail


FAST_CLAIMS = ["shape-parameter", "faxen-shear", "kalman-det-full", "hamiltonian-split"]


@pytest.mark.slow
def test_check_on_the_cluster_gives_the_serial_report(cluster_address, tmp_path, capsys):
    """``kalman check --scheduler tcp://...`` writes the serial JSON report byte for byte."""
    from kalman.cli.main import main

    serial, remote = tmp_path / "serial.json", tmp_path / "remote.json"
    assert main(["check", *FAST_CLAIMS, "--json", str(serial)]) == 0
    capsys.readouterr()
    assert main(["check", *FAST_CLAIMS, "--json", str(remote), "--scheduler", cluster_address]) == 0
    err = capsys.readouterr().err
    assert "Dask worker(s): tcp://127.0.0.1:" in err  # the claims ran on the cluster's workers
    assert remote.read_bytes() == serial.read_bytes()


@pytest.mark.slow
def test_latex_document_claims_on_the_cluster_equal_the_serial_ones(cluster_address):
    """``kalman latex --scheduler``'s claim records, from the cluster, equal the in-process ones."""
    from kalman.claims.records import claim_records
    from kalman.claims.registry import Registry, load_registry

    every = load_registry()
    registry = Registry(tuple(every.get(i) for i in FAST_CLAIMS))
    workers: list[tuple[str, ...]] = []
    remote = claim_records(registry, scheduler=cluster_address, on_workers=workers.append)
    assert remote == claim_records(registry)
    assert workers and all(w.startswith("tcp://127.0.0.1:") for w in workers[0])


def test_latex_refuses_a_bad_scheduler(tmp_path, capsys):
    """``kalman latex --scheduler nowhere`` is one line on stderr, exit status 2, no file."""
    from kalman.cli.main import main

    out = tmp_path / "never.tex"
    assert main(["latex", "--out", str(out), "--scheduler", "nowhere"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err
    assert not out.exists()


def test_check_refuses_a_bad_scheduler(capsys):
    """``kalman check --scheduler nowhere`` is one line on stderr and exit status 2."""
    from kalman.cli.main import main

    assert main(["check", "shape-parameter", "--scheduler", "nowhere"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err


@pytest.mark.slow
def test_sweep_on_the_cluster_gives_the_serial_table(cluster_address, tmp_path, capsys):
    """``kalman sweep --scheduler tcp://...`` of a seeded Monte Carlo sweep writes the serial CSV."""
    from kalman.cli.main import main

    shipped = Path(__file__).resolve().parents[2] / "checks" / "sweeps" / "amplification.toml"
    text = shipped.read_text(encoding="utf-8").replace("n_paths = 200", "n_paths = 24")
    small = tmp_path / "small.toml"
    small.write_text(text.replace("values = [0.5, 1.0, 2.0]", "values = [1.0]"), encoding="utf-8")
    assert main(["sweep", str(small), "--out", str(tmp_path / "serial")]) == 0
    args = ["sweep", str(small), "--out", str(tmp_path / "remote"), "--scheduler", cluster_address]
    assert main(args) == 0
    assert "Dask worker(s): tcp://127.0.0.1:" in capsys.readouterr().err
    name = "amplification-noise-flow-offset.csv"
    serial = (tmp_path / "serial" / name).read_bytes()
    assert (tmp_path / "remote" / name).read_bytes() == serial
    assert serial.count(b"\n") == 1 + 9  # header and 3 offsets x 3 noise levels


def _ensemble_sample():
    """A small noisy-sphere sampler (Section 4.3 set-up) for the chunked ensembles."""
    import functools

    from kalman.checks.experiments.noise_setup import paper_noise_setting

    setting = paper_noise_setting(steps_per_half_period=50)
    return functools.partial(setting.ensemble, True, 0.01)


def test_chunks_partition_the_paths():
    """250 paths in chunks of 100 are 100, 100 and 50; the ensemble has all 250 endpoints."""
    from kalman.stochastic.chunks import chunk_sizes, chunked_ensemble

    assert chunk_sizes(250, 100) == (100, 100, 50) and chunk_sizes(200, 100) == (100, 100)
    ensemble = chunked_ensemble(_ensemble_sample(), 250, 3, chunk_paths=100)
    assert ensemble.endpoints.shape == (250, 3) and ensemble.seed == 3
    other = chunked_ensemble(_ensemble_sample(), 250, 4, chunk_paths=100)
    assert not np.array_equal(other.endpoints, ensemble.endpoints)  # the seed matters


@pytest.mark.slow
def test_chunked_ensemble_on_the_cluster_is_byte_identical(cluster_address):
    """Chunks of a Monte Carlo ensemble run on two workers give the in-process endpoints."""
    from kalman.stochastic.chunks import chunked_ensemble

    here = chunked_ensemble(_ensemble_sample(), 90, 11, chunk_paths=20)
    there = chunked_ensemble(_ensemble_sample(), 90, 11, chunk_paths=20, scheduler=cluster_address)
    assert there.endpoints.tobytes() == here.endpoints.tobytes()


@pytest.mark.slow
def test_figure_data_on_the_cluster_gives_the_same_files(cluster_address, tmp_path):
    """A figure whose data are computed on the cluster is the serial PNG and PDF byte for byte."""
    pytest.importorskip("matplotlib")
    from kalman.checks.figures import figure_specs
    from kalman.export.figures import select_figures, write_figures

    specs = select_figures(figure_specs(), ["leishmania"])
    serial = write_figures(tmp_path / "serial", specs)
    remote = write_figures(tmp_path / "remote", specs, scheduler=cluster_address)
    assert (
        [p.name for p in remote] == [p.name for p in serial] == ["leishmania.png", "leishmania.pdf"]
    )
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(serial, remote))


def test_budget_off_the_main_thread_gives_the_interrupted_verdict():
    """In a worker thread (no signals) a check past its safety net is still reported as such."""
    import dataclasses
    import threading

    from kalman.claims.registry import load_registry
    from kalman.claims.report import run_one

    claim = dataclasses.replace(load_registry().get("faxen-shear"), budget_seconds=1e-9)
    box = {}
    worker = threading.Thread(target=lambda: box.update(r=run_one(claim, claim.printed_latex)))
    worker.start()
    worker.join()
    assert box["r"].outcome.method == "wall-clock safety net"
    relaxed = dataclasses.replace(claim, budget_seconds=600.0)
    worker = threading.Thread(target=lambda: box.update(r=run_one(relaxed, relaxed.printed_latex)))
    worker.start()
    worker.join()
    assert box["r"].outcome.verdict.value == "confirmed"
