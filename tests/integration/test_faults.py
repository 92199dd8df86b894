"""Faults survived: atomic run folders, worker deaths, damaged results, locking, disk errors,
interruption; and re-opening saved results."""

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from test_cli import VALID
from test_study import BASE, SLOW_BASE

from pantosim import CaseError, load_case, open_result, simulate
from pantosim._ownership import claim, write_marker
from pantosim.cli import main
from pantosim.results import Result
from pantosim.study import load_study, run_study
from pantosim.study import runner as study


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def write_study(tmp_path, speeds, base=BASE, extra=""):
    (tmp_path / "base.toml").write_text(base + extra)
    path = tmp_path / "study.toml"
    path.write_text(f'base = "base.toml"\n[sweep]\n"run.speed_kmh" = {speeds}\n')
    return path


# --------------------------------------------------------------------------- a run's folder


def test_a_failed_save_leaves_the_previous_run_whole(tmp_case, tmp_path, monkeypatch):
    path, out = tmp_case(VALID), tmp_path / "out"
    assert invoke("run", path, "--out", out, "--quiet").exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"result.nc", "summary.json", "timeseries.csv", "forces.png", ".pantosim.json"}

    def fail(self, target):
        raise OSError(errno.EIO, "injected write failure")

    monkeypatch.setattr(Result, "to_csv", fail)
    result = invoke("run", path, "--out", out, "--quiet", "--set", "run.speed_kmh=60")
    assert result.exit_code == 1 and "injected write failure" in result.output and "Traceback" not in result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the old run, every file of it
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]  # no staging left


def test_a_new_run_replaces_every_file_and_dead_writers_leftovers_go(tmp_case, tmp_path):
    path, out = tmp_case(VALID), tmp_path / "out"
    assert invoke("run", path, "--out", out, "--quiet").exit_code == 0
    stale = tmp_path / ".out.999999999.abcd.part"  # a staging folder of ours whose writer died
    stale.mkdir()
    write_marker(stale, "staging")
    assert invoke("run", path, "--out", out, "--quiet", "--set", "run.speed_kmh=60").exit_code == 0
    assert not stale.exists()
    assert {p.name for p in out.iterdir()} == {"result.nc", "summary.json", "timeseries.csv", "forces.png",
                                               ".pantosim.json"}
    assert json.loads((out / "summary.json").read_text())["run"]["speed_kmh"] == 60


def test_a_folder_that_is_not_a_run_is_never_replaced(tmp_case, tmp_path):
    path = tmp_case(VALID)
    mine = tmp_path / "work"
    mine.mkdir()
    (mine / "notes.txt").write_text("an engineer's own file")
    result = invoke("run", path, "--out", mine, "--quiet")
    assert result.exit_code == 2 and "not a pantosim run folder" in result.output
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    afile = tmp_path / "afile"
    afile.write_text("x")
    result = invoke("run", path, "--out", afile, "--quiet")
    assert result.exit_code == 2 and "is a file" in result.output and afile.read_text() == "x"


@pytest.mark.parametrize(("code", "said"), [(errno.ENOSPC, "No space left"), (errno.EROFS, "Read-only")])
def test_disk_errors_are_reported_as_such(tmp_case, tmp_path, monkeypatch, code, said):
    def fail(self, *args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(xr.Dataset, "to_netcdf", fail)
    result = invoke("run", tmp_case(VALID), "--out", tmp_path / "out", "--quiet")
    assert result.exit_code == 1 and said in result.output and "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_hdf_error_on_a_full_disk_says_the_disk_is_full(tmp_case, tmp_path, monkeypatch):
    from pantosim import _atomic

    def fail(self, *args, **kwargs):
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", fail)
    monkeypatch.setattr(_atomic.shutil, "disk_usage", lambda path: type("Usage", (), {"free": 0})())
    result = invoke("run", tmp_case(VALID), "--out", tmp_path / "out", "--quiet")
    assert result.exit_code == 1 and "no space left on the device" in result.output


# --------------------------------------------------------------------------- re-use


def test_open_result_and_summary_command(tmp_case, tmp_path):
    out = tmp_path / "out"
    assert invoke("run", tmp_case(VALID), "--out", out, "--quiet").exit_code == 0
    reopened = open_result(out)
    saved = json.loads((out / "summary.json").read_text())
    assert reopened.summary == saved
    assert reopened.dataset.contact_force.shape[1] == saved["run"]["steps"]
    assert open_result(out / "result.nc").summary["pantographs"] == saved["pantographs"]
    printed = invoke("summary", out)
    assert printed.exit_code == 0 and "leading" in printed.output and "trailing" in printed.output
    as_json = json.loads(invoke("summary", out, "--json").stdout)
    assert as_json["pantographs"] == saved["pantographs"]


@pytest.mark.parametrize("damage", ["truncate", "random", "delete", "foreign", "summary"])
def test_damaged_or_foreign_results_are_clear_errors(tmp_case, tmp_path, damage):
    out = tmp_path / "out"
    assert invoke("run", tmp_case(VALID), "--out", out, "--quiet").exit_code == 0
    nc = out / "result.nc"
    if damage == "truncate":
        nc.write_bytes(nc.read_bytes()[:1000])
    elif damage == "random":
        data = bytearray(nc.read_bytes())
        data[5000:5100] = os.urandom(100)
        nc.write_bytes(bytes(data))
    elif damage == "delete":
        nc.unlink()
    elif damage == "foreign":
        xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(tmp_path / "foreign.nc")
        out = tmp_path / "foreign.nc"
    else:
        (out / "summary.json").write_text("{ not json")
    result = invoke("summary", out)
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    with pytest.raises(CaseError):
        open_result(out)
    garbage = tmp_path / "garbage.nc"
    garbage.write_bytes(os.urandom(4096))
    assert invoke("summary", garbage).exit_code == 2


# --------------------------------------------------------------------------- output sized to the question


def test_without_histories_a_step_keeps_only_the_forces_the_statistics_filter(tmp_case):
    # the zero-phase filter needs each pantograph's whole force signal: with histories "none" a
    # step keeps the train's x and speed and P forces (8·(2 + P) bytes, twice while they are
    # joined), not the rows' gaps and heads; peak memory per step is measured between two travels
    import tracemalloc

    def peak_per_step(histories):
        peaks = []
        for end in (60.0, 200.0):
            case = load_case(tmp_case(VALID), {"output.histories": histories, "catenary.n_spans": 30, "run.end": end,
                                                "run.dt": 1e-4})  # chunks of steps alike in both
            simulate(case)  # compiled and imported outside the trace
            tracemalloc.start()
            result = simulate(case)
            peaks.append((result.summary["run"]["steps"], tracemalloc.get_traced_memory()[1]))
            tracemalloc.stop()
        (n0, p0), (n1, p1) = peaks
        return (p1 - p0) / (n1 - n0), len(result.summary["pantographs"])

    none, pantographs = peak_per_step("none")
    full, _ = peak_per_step("full")
    assert none <= 2 * 8 * (2 + pantographs) < full


def test_histories_none_decimate_and_variables_keep_the_statistics(tmp_case, tmp_path):
    full = simulate(load_case(tmp_case(VALID)))
    none = simulate(load_case(tmp_case(VALID), {"output.histories": "none"}))
    thin = simulate(load_case(tmp_case(VALID), {"output.decimate": 10, "output.variables": ["contact_force"]}))
    for other in (none, thin):
        assert other.summary["pantographs"] == full.summary["pantographs"]  # taken on the full signal
    paths = none.save(tmp_path / "none")
    assert set(paths) == {"summary"} and not (tmp_path / "none" / "result.nc").exists()
    with pytest.raises(ValueError, match="no histories"):
        _ = open_result(tmp_path / "none").dataset
    steps = full.summary["run"]["steps"]
    assert list(thin.dataset.data_vars) == ["contact_force"]
    assert thin.dataset.sizes["time"] == -(-steps // 10)
    np.testing.assert_array_equal(thin.dataset.contact_force.values, full.dataset.contact_force.values[:, ::10])


# --------------------------------------------------------------------------- studies


def _die_in(case_ids_and_times: dict, flag_dir: Path):
    """A run_case that kills its worker for the given cases, each a given number of times."""
    real = study.run_case

    def run_case(case_data, case_dir):
        name = Path(case_dir).name
        if name in case_ids_and_times:
            flags = list(flag_dir.glob(f"{name}.*"))
            if len(flags) < case_ids_and_times[name]:
                (flag_dir / f"{name}.{len(flags)}").touch()
                os._exit(9)  # as if killed, or out of memory
        return real(case_data, case_dir)

    return run_case


def test_a_worker_death_is_charged_to_its_case_only(tmp_path, monkeypatch):
    path = write_study(tmp_path, [40, 50, 60, 70, 80, 90])
    loaded = load_study(path)
    ids = [item.case_id for item in loaded.cases]
    flags = tmp_path / "flags"
    flags.mkdir()
    # the first case dies every time; the fourth dies once, then runs
    monkeypatch.setattr(study, "run_case", _die_in({ids[0]: 99, ids[3]: 1}, flags))
    outcome = run_study(loaded, tmp_path / "out", workers=2)
    assert set(outcome.failures) == {ids[0]}
    assert "died 2 times while running it" in outcome.failures[ids[0]]
    assert set(outcome.summaries) == set(ids[1:])
    assert len(list(flags.glob(f"{ids[0]}.*"))) == 2  # run twice, charged twice


def test_damaged_finished_cases_are_recomputed_on_resume(tmp_path):
    path = write_study(tmp_path, [40, 60, 80, 100, 120])
    out = tmp_path / "out"
    first = run_study(load_study(path), out, workers=2)
    assert len(first.summaries) == 5
    folders = [out / "cases" / item.case_id for item in load_study(path).cases]
    (folders[0] / "result.nc").write_bytes((folders[0] / "result.nc").read_bytes()[:100])  # truncated
    (folders[1] / "result.nc").write_bytes(b"")  # empty
    (folders[2] / "result.nc").unlink()  # deleted
    data = bytearray((folders[3] / "result.nc").read_bytes())
    data[-200:] = os.urandom(200)  # random bytes
    (folders[3] / "result.nc").write_bytes(bytes(data))
    again = run_study(load_study(path), out, workers=2)
    assert again.skipped == 1 and not again.failures and len(again.summaries) == 5
    for folder in folders:
        open_result(folder)  # every file intact again
    for cid, summary in first.summaries.items():  # recomputed to the same statistics, bit for bit
        assert again.summaries[cid]["pantographs"] == summary["pantographs"]


def test_a_second_study_on_the_same_folder_is_refused(tmp_path):
    path = write_study(tmp_path, [40, 60])
    out = tmp_path / "out"
    claim(out, "study")  # as the first study does before it takes the lock
    with study._study_lock(out):
        with pytest.raises(CaseError, match="another study is running"):
            run_study(load_study(path), out, workers=1)
        result = invoke("study", path, "--out", out, "--quiet")
        assert result.exit_code == 2 and "another study is running" in result.output
    assert len(run_study(load_study(path), out, workers=1).summaries) == 2  # free again


def test_a_full_disk_fails_cases_and_a_resume_completes(tmp_path, monkeypatch):
    path = write_study(tmp_path, [40, 60, 80])
    out = tmp_path / "out"

    def full(self, folder, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with monkeypatch.context() as patch:
        patch.setattr(Result, "write_files", full)
        outcome = run_study(load_study(path), out, workers=2)
    assert len(outcome.failures) == 3 and all("No space left" in e for e in outcome.failures.values())
    assert not list((out / "cases").iterdir())  # nothing half-written
    resumed = run_study(load_study(path), out, workers=2)
    assert not resumed.failures and len(resumed.summaries) == 3


def test_histories_none_study_and_summary_of_a_study_folder(tmp_path):
    path = write_study(tmp_path, [40, 60, 80], extra='\n[output]\nhistories = "none"\n')
    out = tmp_path / "out"
    result = invoke("study", path, "--out", out, "--quiet", "--workers", "2")
    assert result.exit_code == 0, result.output
    assert not list((out / "cases").glob("*/result.nc"))
    rows = json.loads(invoke("summary", out, "--json").stdout)
    assert len(rows) == 6 and {r["pantograph"] for r in rows} == {"leading", "trailing"}
    assert sorted({r["run.speed_kmh"] for r in rows}) == [40, 60, 80]
    assert invoke("summary", out).exit_code == 0


def _children(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


@pytest.mark.slow
def test_killing_the_study_kills_its_workers(tmp_path):
    path = write_study(tmp_path, [40, 50, 60, 70, 80, 90], base=SLOW_BASE)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "pantosim", "study", str(path), "--out", str(out), "--workers", "2", "--quiet"]
    with subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as proc:
        deadline = time.time() + 120
        workers = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.1)
            workers = _children(proc.pid)
        proc.kill()
        proc.wait()
    assert workers
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True).stdout.strip()
    return bool(state) and not state.startswith("Z")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_exits_130_and_leaves_no_half_run(tmp_case, tmp_path, sig):
    path = tmp_case(SLOW_BASE.replace("n_spans = 5", "n_spans = 40"))
    out = tmp_path / "out"
    as_terminal = ("import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
                   "runpy.run_module('pantosim', run_name='__main__', alter_sys=True)")
    command = [sys.executable, "-c", as_terminal, "run", str(path), "--out", str(out), "--quiet"]
    with subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as proc:
        time.sleep(4)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and not out.exists()


@pytest.mark.slow
def test_a_lost_dask_worker_is_survived(tmp_path):
    """A worker of a Dask LocalCluster killed mid-study: its tasks run elsewhere (or on the
    restarted worker), nothing finished is lost, no case fails."""
    import threading

    from distributed import Client, LocalCluster

    path = write_study(tmp_path, [40, 50, 60, 70, 80, 90], base=SLOW_BASE)
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        found = {}
        runner = threading.Thread(target=lambda: found.update(outcome=run_study(
            load_study(path), out, scheduler=cluster.scheduler_address)))
        runner.start()
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "cases").glob("*/summary.json")):
            time.sleep(0.05)
        finished_before = {p.parent.name for p in (out / "cases").glob("*/summary.json")}
        os.kill(pids[0], signal.SIGKILL)
        runner.join(timeout=300)
    outcome = found["outcome"]
    assert finished_before, "no case finished before the kill"
    assert not outcome.failures and len(outcome.summaries) == 6
    assert finished_before <= set(outcome.summaries)


def test_a_study_s_histories_open_lazily_from_one_store(tmp_path):
    import dask.array

    from pantosim import open_study_histories
    from pantosim.study.finish import finish_study

    path = write_study(tmp_path, [40, 80, 120])
    out = tmp_path / "out"
    outcome = run_study(load_study(path), out, workers=2)
    finish_study(outcome)
    store = open_study_histories(out)
    assert dict(store.sizes) == {"case": 3, "pantograph": 2, "sample": max(
        s["run"]["steps"] for s in outcome.summaries.values())}
    assert isinstance(store.contact_force_filtered.data, dask.array.Array)  # lazily, a chunk per case
    assert sorted(store["run.speed_kmh"].values.tolist()) == [40.0, 80.0, 120.0]
    for index, case_id in enumerate(store.case.values):
        with xr.open_dataset(out / "cases" / case_id / "result.nc") as one:
            n = one.sizes["time"]
            np.testing.assert_array_equal(store.contact_force_filtered[index, :, :n].values,
                                          one.contact_force_filtered.values)
            np.testing.assert_array_equal(store.time[index, :n].values, one.time.values)
            assert np.isnan(store.contact_force_filtered[index, :, n:].values).all()
