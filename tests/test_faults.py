"""Faults lose nothing (issue 33): builds that share a folder take turns and the index lists what the files
prove; caches are written atomically under unique names and rebuilt when unreadable; a full disk leaves
nothing half-written; a killed build leaves no worker behind and resumes."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import psutil
import pytest

from safemotion.cli import main
from safemotion.library.store import Library
from safemotion.model import compiled
from safemotion.model.compiled import CacheWarning

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "examples" / "scene_obstacles.json"
CLI = [sys.executable, "-m", "safemotion.cli"]


def warm_cache_copy(folder: Path, without: tuple[str, ...] = ("cost_to_go",)) -> Path:
    """A cache folder holding links to this run's compiled models (so nothing is compiled again) but none of
    the entries under `without`: those are cold."""
    folder.mkdir(parents=True, exist_ok=True)
    source = compiled.cache_dir()
    if source.is_dir():
        for p in source.iterdir():
            if p.is_file() and p.suffix == ".so":
                os.symlink(p, folder / p.name)
    return folder


def run(args: list[str], cache: Path | None = None, **kwargs) -> subprocess.Popen:
    env = {**os.environ, **({"SAFEMOTION_CACHE": str(cache)} if cache else {})}
    return subprocess.Popen(
        CLI + args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, **kwargs
    )


def test_two_builds_into_one_folder_take_turns_and_the_index_lists_both(hoap3, tmp_path):
    folder = tmp_path / "lib"
    a = run(["library", "build", "-o", str(folder), "--steps", "R1-L1", "--workers", "1"])
    time.sleep(1.0)
    b = run(["library", "build", "-o", str(folder), "--steps", "L1-R1", "--workers", "1"])
    (_, err_a), (_, err_b) = a.communicate(timeout=900), b.communicate(timeout=900)
    assert a.returncode == 0 and b.returncode == 0, (err_a[-2000:], err_b[-2000:])
    lib = Library.load(folder, hoap3)
    assert {"R1-L1", "L1-R1"} <= {n for n, e in lib.steps.items() if e["certified"]} and not lib.demoted
    assert "waiting" in err_a + err_b  # one of them waited for the other's lock
    # a later build asking for both plans nothing and keeps the index complete
    c = run(["library", "build", "-o", str(folder), "--steps", "R1-L1,L1-R1", "--workers", "1"])
    out_c, err_c = c.communicate(timeout=900)
    assert c.returncode == 0 and "2/2 steps certified" in out_c, err_c[-2000:]
    assert {"R1-L1", "L1-R1"} <= set(Library.load(folder, hoap3).steps)


def test_a_killed_build_leaves_no_worker_and_resumes(hoap3, tmp_path):
    folder = tmp_path / "lib"
    build = run(
        ["library", "build", "-o", str(folder), "--steps", "R1-L1,L2-R1", "--workers", "2"],
        start_new_session=True,
    )
    parent = psutil.Process(build.pid)
    deadline = time.time() + 120
    while time.time() < deadline and len(parent.children()) < 2:
        time.sleep(0.2)
    workers = parent.children(recursive=True)
    assert len(workers) >= 2, "the pool did not start"
    time.sleep(2.0)  # the workers are planning
    os.kill(build.pid, signal.SIGKILL)
    build.communicate(timeout=30)
    gone, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, f"{len(alive)} workers outlived their killed parent"
    again = run(["library", "build", "-o", str(folder), "--steps", "R1-L1,L2-R1", "--workers", "2"])
    out, err = again.communicate(timeout=900)
    assert again.returncode == 0 and "2/2 steps certified" in out, err[-2000:]
    assert not Library.load(folder, hoap3).demoted


def test_two_cold_walks_on_one_empty_cache(tmp_path):
    """The cost-to-go table was written through one fixed temporary name: two cold walks crashed."""
    cache = warm_cache_copy(tmp_path / "cache")
    procs = [run(["walk", str(SCENE), "-o", str(tmp_path / f"w{i}"), "--no-report"], cache) for i in range(2)]
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-2000:]
    assert len(list((cache / "cost_to_go").glob("*.npz"))) >= 1
    assert not [p for p in (cache / "cost_to_go").iterdir() if ".tmp" in p.name]


def test_an_unreadable_cost_to_go_entry_is_rebuilt_with_one_warning(tmp_path, capsys, monkeypatch):
    cache = warm_cache_copy(tmp_path / "cache")
    monkeypatch.setenv("SAFEMOTION_CACHE", str(cache))
    assert main(["walk", str(SCENE), "-o", str(tmp_path / "a"), "--no-report"]) == 0
    for entry in (cache / "cost_to_go").glob("*.npz"):
        entry.write_bytes(entry.read_bytes()[:100])  # truncated
    capsys.readouterr()
    with warnings.catch_warnings():  # as a plain run shows them: the CLI prints its own in one line
        warnings.simplefilter("always", CacheWarning)
        warnings.showwarning = warnings._showwarning_orig
        assert main(["walk", str(SCENE), "-o", str(tmp_path / "b"), "--no-report"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "cache entry" in line]
    assert (
        len(lines) == 1
        and lines[0].startswith("warning: cost-to-go cache entry")
        and "rebuilding" in lines[0]
    )
    assert (
        json.loads((tmp_path / "a" / "footsteps.json").read_text())["steps"]
        == json.loads((tmp_path / "b" / "footsteps.json").read_text())["steps"]
    )


def test_a_truncated_compiled_model_is_rebuilt_with_one_warning(tmp_path, monkeypatch):
    monkeypatch.setenv("SAFEMOTION_CACHE", str(tmp_path))
    x = ca.SX.sym("x")
    f = ca.Function("fault_probe", [x], [ca.sin(x) * x])
    assert float(compiled.compiled(f)(0.5)) == pytest.approx(float(f(0.5)))
    (so,) = tmp_path.glob("fault_probe_*.so")
    so.write_bytes(so.read_bytes()[:64])
    with pytest.warns(CacheWarning, match="rebuilding"):
        g = compiled.compiled(f)
    assert float(g(0.5)) == pytest.approx(float(f(0.5)))
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_two_processes_needing_one_new_model_compile_it_once(tmp_path, monkeypatch):
    """A library build's workers (or two tests) that need the same model on a cold cache: one compiles it,
    the other waits on its lock and loads the file (before, both compiled it: a minute each for a Hessian)."""
    import threading

    monkeypatch.setenv("SAFEMOTION_CACHE", str(tmp_path))
    x = ca.SX.sym("x")
    f = ca.Function("lock_probe", [x], [ca.cos(x) * x])
    real, calls, results = compiled._compile, [], []

    def slow_compile(*args):
        calls.append(args[1])
        time.sleep(0.5)  # the other caller arrives while this one compiles
        return real(*args)

    monkeypatch.setattr(compiled, "_compile", slow_compile)
    threads = [threading.Thread(target=lambda: results.append(compiled.compiled(f))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert calls == ["lock_probe"] and len(results) == 2
    assert all(float(g(0.5)) == pytest.approx(float(f(0.5))) for g in results)


@pytest.fixture
def tiny_disk(tmp_path):
    """A 1 MiB tmpfs where this machine lets us mount one (root); else skipped with the reason (the staged
    output's monkeypatched write failures are tested in test_fuzz_inputs.py)."""
    where = tmp_path / "disk"
    where.mkdir()
    result = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(where)], capture_output=True, text=True
    )
    if result.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {result.stderr.strip()}")
    yield where
    subprocess.run(["umount", str(where)], check=False)


def test_a_full_disk_leaves_nothing_behind(hoap3, tmp_path, tiny_disk, capsys):
    from safemotion.trajectory.motion import rest_motion
    from test_certify import standing

    motion = rest_motion(hoap3, "right", 1.0, posture=standing())
    (tiny_disk / "ballast").write_bytes(b"\0" * 700_000)  # what is left cannot hold the report
    path = motion.save(tmp_path / "m.json")
    code = main(["report", str(path), "-o", str(tiny_disk / "report")])
    err = capsys.readouterr().err
    assert code == 3 and err.startswith("error:") and "space" in err.lower(), err
    assert sorted(p.name for p in tiny_disk.iterdir()) == ["ballast"]  # no folder, no staging, no .tmp
    code = main(["walk", str(SCENE), "-o", str(tiny_disk / "walk")])
    assert code == 3 and sorted(p.name for p in tiny_disk.iterdir()) == ["ballast"]


def test_exit_codes_are_documented(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for code in ("0 ", "1 ", "2 ", "3 ", "4 ", "70 ", "130 "):
        assert f"\n  {code}" in text or f" {code}" in text
    readme = (ROOT / "README.md").read_text()
    assert "| 4 | undecided" in readme


def test_interrupting_a_pool_stops_its_workers():
    """Ctrl-C (or any error) in the caller terminates the pool's workers at once; the jobs are lost, the
    build resumes from its files."""
    from safemotion.library.executor import run_jobs

    gen = run_jobs(time.sleep, [0.0, 30.0, 30.0, 30.0], workers=2)
    before = set(psutil.Process().children())
    start = time.time()
    first = next(gen)
    workers = set(psutil.Process().children()) - before
    assert len(workers) == 2
    gen.close()  # what a KeyboardInterrupt in the consumer does to the generator
    _, alive = psutil.wait_procs(list(workers), timeout=10)
    assert first == (0.0, None) and not alive and time.time() - start < 20


def test_a_cache_warning_is_one_line(capsys):
    import safemotion.cli.app as cli
    from safemotion.errors import CacheWarning as Warned

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = warnings._showwarning_orig  # what a plain run has (pytest records instead)
        cli.warnings_in_one_line()
        warnings.warn(
            "cost-to-go cache entry X could not be loaded (truncated); rebuilding it", Warned, stacklevel=1
        )
    assert (
        capsys.readouterr().err
        == "warning: cost-to-go cache entry X could not be loaded (truncated); rebuilding it\n"
    )


def test_two_cold_verifies_on_one_empty_cache(hoap3, tmp_path):
    """Both compile the interval interpreter into the same empty cache at once (unique temporary names, an
    atomic rename): both certify, and the cache holds one whole library and no temporary file."""
    from safemotion.trajectory.motion import rest_motion
    from test_certify import standing

    path = rest_motion(hoap3, "right", 1.0, posture=standing()).save(tmp_path / "still.json")
    cache = tmp_path / "empty-cache"
    procs = [run(["verify", str(path)], cache) for _ in range(2)]
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0 and "CERTIFIED" in out, err[-2000:]
    assert list(cache.glob("interval_interpreter_*.so")) and not [
        p for p in cache.iterdir() if ".tmp" in p.name
    ]
