"""Sweeps on Dask (issue #17): serial == LocalCluster, resume after a kill, a killed worker, a cluster.

Small sweeps (8-16 designs, 40-120 targets) keep this file at ~55 s on the 2-core machine under a load
average of 8 (other sessions' work), less on a quiet one.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from snakeik.sweep.evaluate import TIMING_COLUMNS
from snakeik.sweep.execute import chunk_designs, run_sweep, tasks_size
from snakeik.sweep.spec import load_spec
from snakeik.sweep.store import ResultStore, read_results, results_as_rows

BIN = Path(sys.executable).parent

SPEC = """
name = "test"
seed = 7
scenes = ["paper_fig9"]
[design]
connecting_mm = {connecting}
proper_mm = [45.0, 53.12]
lead_links = {lead_links}
link_radius_mm = [2.0, 3.0]
[targets]
type = "box"
lo = [-20.0, -60.0, -20.0]
hi = [100.0, 60.0, 80.0]
shape = [8, 8, 8]
subsample = {targets}
[metrics]
clearance_mm = 1.0
clearance_samples = 8
dexterity_rad = 0.5
torque = true
[execution]
designs_per_task = {per_task}
flush_seconds = {flush}
"""


def write_spec(
    tmp: Path,
    *,
    lead_links: str = "[2, 4]",
    connecting: str = "[9.0, 11.0]",
    targets: int = 40,
    per_task: int = 2,
    flush: float = 5.0,
) -> Path:
    p = tmp / "spec.toml"
    text = SPEC.format(
        lead_links=lead_links, connecting=connecting, targets=targets, per_task=per_task, flush=flush
    )
    p.write_text(text)
    return p


def values(rows: list[dict]) -> list[dict]:
    """Rows without their timing columns, NaN made comparable."""
    out = []
    for r in rows:
        d = {k: v for k, v in r.items() if k not in TIMING_COLUMNS}
        out.append({k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()})
    return out


def assert_full_set(out: Path, reference: list[dict]) -> None:
    keys = read_results(out, ["key"]).column("key").to_pylist()
    assert len(keys) == len(set(keys)), "a design was written twice"
    assert values(results_as_rows(out)) == values(reference)


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict]]:
    tmp = tmp_path_factory.mktemp("serial")
    spec = load_spec(write_spec(tmp))
    run = run_sweep(spec, tmp / "out", workers=0)
    assert run.evaluated == run.designs == 16 and run.workers == 0
    return tmp, results_as_rows(tmp / "out")


def test_serial_rows_are_complete_and_sane(serial: tuple[Path, list[dict]]) -> None:
    _, rows = serial
    assert len(rows) == 16 and {r["status"] for r in rows} == {"ok"}
    four = [r for r in rows if r["lead_links"] == 4]
    two = [r for r in rows if r["lead_links"] == 2]
    assert all(0.5 < r["reach_fraction"] <= 1.0 for r in four)
    assert all(r["reach_fraction"] == 0.0 for r in two)  # a 2-link module reaches a surface, not a box's grid
    for r in four:
        assert r["clear_fraction"] <= r["reach_fraction"] and r["dexterity_fraction"] <= r["reach_fraction"]
        assert len(r["max_torque_nm"]) == 4 and r["max_torque_nm_max"] == max(r["max_torque_nm"]) > 0
    assert sum(r["paper_design"] for r in rows) == 2  # 11 / 53.12 mm, 4 links, two radii


def test_local_cluster_equals_serial(serial: tuple[Path, list[dict]], tmp_path: Path) -> None:
    tmp, reference = serial
    run = run_sweep(load_spec(tmp / "spec.toml"), tmp_path / "out", workers=2)
    assert run.workers == 2 and run.evaluated == 16 and run.tasks == 8  # designs_per_task = 2: all on Dask
    assert_full_set(tmp_path / "out", reference)
    again = run_sweep(load_spec(tmp / "spec.toml"), tmp_path / "out", workers=2)
    assert again.skipped == 16 and again.evaluated == 0  # a rerun skips every key, starts no cluster
    assert_full_set(tmp_path / "out", reference)


def test_killed_worker_loses_and_duplicates_nothing(tmp_path: Path) -> None:
    from dask.distributed import Client, LocalCluster

    spec_path = write_spec(tmp_path, lead_links="[4]", targets=80, per_task=1)
    reference = run_sweep(load_spec(spec_path), tmp_path / "serial", workers=0)
    assert reference.evaluated == 8
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None, scheduler_port=0
    )
    client = Client(cluster)
    killed: dict[str, object] = {}
    calls = []
    try:
        pids = client.run(os.getpid)

        def kill_one(_rows: int) -> None:
            calls.append(_rows)
            if killed:  # designs_per_task is fixed: every task runs on Dask
                return
            busy = client.processing()
            addr = max(pids, key=lambda a: len(busy.get(a, ())))  # the worker with a task in flight
            killed.update(addr=addr, pid=pids[addr], processing=len(busy.get(addr, ())))
            os.kill(pids[addr], signal.SIGKILL)

        run = run_sweep(load_spec(spec_path), tmp_path / "out", client=client, on_rows=kill_one)
        assert killed["processing"] >= 1  # the worker died with work on it
        assert killed["pid"] not in client.run(os.getpid).values()
    finally:
        client.close()
        cluster.close()
    assert run.evaluated == 8
    assert_full_set(tmp_path / "out", results_as_rows(tmp_path / "serial"))


def test_local_workers_keep_default_malloc_trimming() -> None:
    from snakeik.sweep.execute import _local_cluster, _shutdown

    os.environ["MALLOC_TRIM_THRESHOLD_"] = "65536"  # what an earlier default LocalCluster leaves behind
    client, cluster = _local_cluster(1)
    try:
        env = client.run(
            lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS"))
        )
        assert list(env.values()) == [(None, "1")]  # 1.7x faster metric code (docs/sweeps.md)
    finally:
        _shutdown(client, cluster)


def _snakeik(*args: str, **kw: object) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "snakeik"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: killed as a whole
        **kw,  # type: ignore[arg-type]
    )


def _kill_group(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)  # reaps it and closes its pipes


def test_resume_after_kill_gives_full_set_without_duplicates(tmp_path: Path) -> None:
    spec_path = write_spec(
        tmp_path, lead_links="[4]", connecting="[9.0, 10.0, 11.0, 12.0]", targets=120, per_task=1, flush=0.0
    )
    reference = tmp_path / "serial"
    run_sweep(load_spec(spec_path), reference, workers=0)
    out = tmp_path / "out.parquet"
    proc = _snakeik("sweep", str(spec_path), "--out", str(out), "--workers", "0")
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.02)
    finally:
        _kill_group(proc)
    partial = read_results(out, ["key"]).num_rows
    assert 3 <= partial < 16  # killed part-way
    done = subprocess.run(
        [str(BIN / "snakeik"), "sweep", str(spec_path), "--out", str(out), "--workers", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert f"{partial} already in" in done.stdout
    assert_full_set(out, results_as_rows(reference))
    assert not list(out.glob(".part-*")) and not (out / "_lock").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def external_cluster(tmp_path: Path):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []

    def start(*cmd: str) -> None:
        procs.append(
            subprocess.Popen(
                cmd,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
                cwd=tmp_path,
            )
        )

    try:
        start(str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
        start(
            str(BIN / "dask"), "worker", addr, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
            "--no-dashboard", "--death-timeout", "60",
        )  # fmt: skip
        yield addr
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=20)


def test_cli_against_an_existing_scheduler(
    serial: tuple[Path, list[dict]], external_cluster: str, tmp_path: Path
) -> None:
    tmp, reference = serial
    out = tmp_path / "results.parquet"
    done = subprocess.run(
        [
            str(BIN / "snakeik"),
            "sweep",
            str(tmp / "spec.toml"),
            "--out",
            str(out),
            "--scheduler",
            external_cluster,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "on 1 Dask worker(s)" in done.stdout and "16 evaluated" in done.stdout
    assert_full_set(out, reference)


def test_scheduler_that_is_not_there_is_one_line(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    done = subprocess.run(
        [str(BIN / "snakeik"), "sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
         f"tcp://127.0.0.1:{_free_port()}", "--timeout", "2"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "cannot connect to the Dask scheduler" in done.stderr


def test_writer_keeps_one_row_per_key(tmp_path: Path, serial: tuple[Path, list[dict]]) -> None:
    _, rows = serial
    with ResultStore(tmp_path / "o", rows[0]["fingerprint"], flush_seconds=0) as store:
        assert store.add(rows[:5]) == 5
        assert store.add(rows[3:8]) == 3  # a retried task's rows: the repeated keys are dropped
        assert store.duplicates == 2
    store = ResultStore(tmp_path / "o", rows[0]["fingerprint"])
    try:
        assert store.add(rows) == len(rows) - 8  # a rerun knows the keys on disk
    finally:
        store.close()
    keys = read_results(tmp_path / "o", ["key"]).column("key").to_pylist()
    assert sorted(keys) == sorted(r["key"] for r in rows)


def test_writer_refuses_other_evaluation_and_a_live_lock(tmp_path: Path) -> None:
    ResultStore(tmp_path / "o", "aaaa").close()
    with pytest.raises(ValueError, match="other targets, scenes or metrics"):
        ResultStore(tmp_path / "o", "bbbb")
    (tmp_path / "o" / "_lock").write_text(f'{{"pid": {os.getpid()}, "host": "{socket.gethostname()}"}}')
    with pytest.raises(RuntimeError, match="another sweep"):
        ResultStore(tmp_path / "o", "aaaa")
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    (tmp_path / "o" / "_lock").write_text(f'{{"pid": {int(dead.stdout)}, "host": "{socket.gethostname()}"}}')
    (tmp_path / "o" / ".part-x.parquet.tmp").write_text("half-written")
    ResultStore(tmp_path / "o", "aaaa").close()  # a killed writer's lock and temporary part are cleaned up
    assert not (tmp_path / "o" / ".part-x.parquet.tmp").exists()
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="is a file"):
        ResultStore(tmp_path / "f", "aaaa")


def test_tasks_are_sized_from_designs_timed_on_the_client(tmp_path: Path) -> None:
    text = write_spec(tmp_path).read_text().replace("designs_per_task = 2\n", "task_seconds = 1.0\n")
    (tmp_path / "spec.toml").write_text(text)
    run = run_sweep(load_spec(tmp_path / "spec.toml"), tmp_path / "out", workers=0)
    # one warm-up design and 1-4 timed ones on the client, then tasks of ~1 s (at least 4 per worker)
    assert run.evaluated == 16 and 1 <= run.designs_per_task <= math.ceil(14 / 4)
    assert any(run.tasks == 1 + c + math.ceil((15 - c) / run.designs_per_task) for c in range(1, 5))


def test_task_sizing() -> None:
    assert tasks_size(0.01, 1.0, 10_000, 2) == 100  # ~1 s of work per task
    assert tasks_size(0.01, 1.0, 40, 2) == 5  # but at least 4 tasks per worker
    assert tasks_size(5.0, 1.0, 100, 2) == 1
    chunks = chunk_designs(list(range(7)), 3)  # type: ignore[arg-type]
    assert [len(c) for c in chunks] == [3, 3, 1] and sum(chunks, ()) == tuple(range(7))


@pytest.mark.slow
def test_resume_after_killing_a_local_cluster_sweep(tmp_path: Path) -> None:
    # full-size variant: the CLI on a 2-worker LocalCluster killed (client, nannies and workers at once)
    spec_path = write_spec(
        tmp_path, lead_links="[4]", connecting="[8.0, 9.0, 10.0, 11.0, 12.0, 13.0]", targets=200, per_task=1
    )
    text = spec_path.read_text().replace("flush_seconds = 5.0", "flush_seconds = 0.0")
    spec_path.write_text(text)
    reference = tmp_path / "serial"
    run_sweep(load_spec(spec_path), reference, workers=0)
    out = tmp_path / "out.parquet"
    proc = _snakeik("sweep", str(spec_path), "--out", str(out), "--workers", "2")
    try:
        deadline = time.monotonic() + 300
        while len(list(out.glob("part-*.parquet"))) < 6 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
    finally:
        _kill_group(proc)
    partial = read_results(out, ["key"]).num_rows
    assert 6 <= partial < 24
    done = subprocess.run(
        [str(BIN / "snakeik"), "sweep", str(spec_path), "--out", str(out), "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert f"{partial} already in" in done.stdout
    assert_full_set(out, results_as_rows(reference))
