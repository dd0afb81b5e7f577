"""Reproducible planning and the compiled-kernel cache.

The optimal planner's budget is work (refinement rounds), so the same command gives the
same numbers bit for bit whether the kernels were just compiled or loaded from the cache,
and whether the machine is idle or busy. The cache is keyed to the kernel sources: machine
code compiled from other sources is deleted before anything loads it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from conftest import ROOT

# the demo's plan without the waypoint placement (its flight-model kernels are not what this is
# about, and it would triple the three runs' time)
DEMO = ["plan", "examples/airfield_survey.csv", "--airspeed", "22", "--firmware", "ardupilot",
        "--home", "47.397742,8.545594,488", "--placement", "plain", "--json"]


def _plan(cache_dir, *extra):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-m", "uavmission", *DEMO, *extra], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout), out.stderr


def _burn(seconds: float):
    """A process that keeps one core busy (the machine 'loaded')."""
    return subprocess.Popen([sys.executable, "-c", f"import time\nt = time.time() + {seconds}\nwhile time.time() < t: pass"])


def _own_cache() -> set:
    """The machine code cached beside the package's sources (the cache of every run without
    NUMBA_CACHE_DIR)."""
    out = subprocess.run([sys.executable, "-c", "import uavmission.kernels as K\nfor f in K.cached_files(): print(f)"],
                         cwd=ROOT, env={k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"},
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return set(out.stdout.split())


def test_same_numbers_cold_warm_and_loaded(tmp_path):
    own = _own_cache()
    cold, err_cold = _plan(tmp_path / "cache")
    assert "compiling the planning kernels" in err_cold and "compiled in" in err_cold
    warm, err_warm = _plan(tmp_path / "cache")
    assert "compiling" not in err_warm
    burners = [_burn(60), _burn(60)]
    try:
        loaded, _ = _plan(tmp_path / "cache")
    finally:
        for b in burners:
            b.kill()
            b.wait()
    for key in ("length_m", "lower_bound_m", "gap", "headings_deg", "items", "rounds"):
        assert cold[key] == warm[key] == loaded[key], key
    assert cold["stopped"] == "gap" and cold["gap"] <= 1e-3
    # a cold start in another cache leaves the one beside the sources as it was
    assert own <= _own_cache()


def test_a_time_limit_that_cuts_the_run_short_says_so(tmp_path, capsys):
    from uavmission.cli import main
    rc = main(["plan", "examples/airfield_survey.csv", "--radius", "80", "--gap", "0", "--time-limit", "0.2",
               "-o", str(tmp_path / "m.plan")])
    out = capsys.readouterr().out
    assert rc == 0 and "stopped by --time-limit after" in out and "before the gap was reached" in out


def _kernel_cache_probe(cache_dir, code: str) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_stale_cache_from_other_sources_is_deleted_before_use(tmp_path):
    cache = tmp_path / "cache"
    # where numba would keep kernel.py's machine code under this NUMBA_CACHE_DIR, and a file there
    where = _kernel_cache_probe(cache, "import os\nfrom numba.core.caching import UserProvidedCacheLocator as L\n"
                                       "import uavmission.kernels as K\n"
                                       "m = next(p for p in K.kernel_modules() if p.name == 'kernel.py')\n"
                                       "print(os.path.join(os.environ['NUMBA_CACHE_DIR'], "
                                       "L.get_suitable_cache_subpath(str(m))))")
    os.makedirs(where)
    stale = [os.path.join(where, n) for n in ("kernel.pair_lengths-391.py311.nbi", "kernel.pair_lengths-391.py311.1.nbc")]
    for f in stale:
        open(f, "w").write("machine code of older sources")
    (cache / "uavmission-kernels.json").write_text(json.dumps({"key": "older-sources", "warm": ["dubins"]}))
    # importing the Dubins package checks the key first: the stale files go, the key is the current one
    got = _kernel_cache_probe(cache, "import uavmission.dubins, uavmission.kernels as K\nprint(K.cache_key())")
    assert not any(os.path.exists(f) for f in stale)
    stamp = json.loads((cache / "uavmission-kernels.json").read_text())
    assert stamp == {"key": got, "warm": []}
    # with the current key nothing is deleted
    for f in stale:
        open(f, "w").write("x")
    _kernel_cache_probe(cache, "import uavmission.dubins")
    assert all(os.path.exists(f) for f in stale)


def test_cache_command_clears_and_reports(tmp_path):
    cache = tmp_path / "cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    run = lambda *a: subprocess.run([sys.executable, "-m", "uavmission", "cache", *a], cwd=ROOT, env=env,  # noqa: E731
                                    capture_output=True, text=True, timeout=120)
    info = json.loads(run("info", "--json").stdout)
    assert info["warm"] is False and len(info["cache_key"]) == 16
    assert "dubins/kernel.py" in info["kernel_modules"] and "plan/_optkernels.py" in info["kernel_modules"]
    t0 = time.perf_counter()
    out = run("clear")
    assert out.returncode == 0 and out.stdout.startswith("removed ") and time.perf_counter() - t0 < 60
