"""The run-time manager from Python: the simulator and scenarios equal `parvis rtm simulate`,
a Manager driven by a Python loop, a workload written in Python, and the errors."""
import math

import pytest

import parvis
from conftest import SOURCE_DIR, run_cli_json


def fig9_scenario(sim, seed):
    # As `parvis rtm simulate` scales it: targets up to 0.9 of the platform's fastest point / 0.99.
    space = sim.space()
    best = max(sim.true_point(parvis.Knobs(c, f))["fps"]
               for f in space.freq_khz for c in range(1, space.max_cores + 1))
    scale = best / 0.99
    return parvis.paper_fig9_scenario(seed, 0.1 * scale, 0.9 * scale)


@pytest.mark.parametrize("seed", [1, 2])
def test_simulated_scenario_equals_cli(seed):
    cli = run_cli_json("rtm", "simulate", "--seed", seed)
    by_policy = {p["policy"]: p for p in cli["policies"]}
    for policy in ("rtm", "dvfs-only", "dvfs-ideal", "performance", "powersave", "oracle"):
        sim = parvis.SimulatedPlatform.builtin("xeon-phi", seed=seed)
        r = parvis.run_scenario(sim, fig9_scenario(sim, seed), policy=policy)
        c = by_policy[policy]
        assert r["frames"] == c["frames"]
        assert r["mean_power_w"] == c["mean_power_w"]
        assert r["tracking_error_percent"] == c["tracking_error_percent"]
        assert r["deadline_miss_percent"] == c["deadline_miss_percent"]
        assert r["latency_p95_ms"] == c["latency_p95_ms"]
        assert len(r["trace"]) == r["frames"] + r["train_frames"]


def test_platform_events_equal_cli():
    # thermal-cap-8 caps its clock at 120 s: the truth-based policies follow the platform's
    # current state (TruePointNow, refreshed per event) as in `parvis rtm simulate`.
    path = str(SOURCE_DIR / "data" / "platforms" / "thermal-cap-8.json")
    cli = run_cli_json("rtm", "simulate", "--platform", path, "--seed", 1)
    lo, hi = cli["target_fps_range"]
    by_policy = {p["policy"]: p for p in cli["policies"]}
    for policy in ("rtm", "dvfs-ideal", "oracle"):
        sim = parvis.SimulatedPlatform.load(path, seed=1)
        r = parvis.run_scenario(sim, parvis.paper_fig9_scenario(1, lo, hi), policy=policy)
        assert r["mean_power_w"] == by_policy[policy]["mean_power_w"]
        assert r["deadline_miss_percent"] == by_policy[policy]["deadline_miss_percent"]
        # Past the cap, the top level's truth is the 1800 MHz level's.
        assert sim.now_s > 120
        top = sim.true_point(parvis.Knobs(8, sim.space().freq_khz[-1]))
        assert top == sim.true_point(parvis.Knobs(8, 1800000))


def test_manager_driven_by_a_python_loop():
    # A workload whose frame takes 120 ms / cores + 4 ms: the cheapest point reaching 20 fps is
    # 3 cores (2 cores take 64 ms, too slow; 3 take 44 ms).
    space = parvis.KnobSpace(max_cores=8)
    rtm = parvis.Manager(space)
    rtm.set_constraint(target_fps=20)
    chosen = []
    for _ in range(60):
        k = rtm.next_knobs()
        rtm.observe(k, latency_ms=120.0 / k.cores + 4.0)
        if not rtm.training:
            chosen.append(k.cores)
    assert rtm.stats["learnings"] >= 1 and not rtm.stats["has_power_model"]
    assert rtm.stats["settle_ms"] == 0.0  # no settling cost in this workload
    assert chosen and chosen[-1] == 3, chosen
    assert rtm.choice["feasible"] and rtm.choice["knobs"] == parvis.Knobs(3, 0)


def test_manager_counts_effective_cores_with_core_capacity():
    # 2 fast cores, then 4 at half their throughput: a frame takes 60 ms / S(c) + 4 ms with S
    # the summed capacity (1, 2, 2.5, 3, 3.5, 4). 40 fps (25 ms) needs S >= 2.86: 4 cores.
    capacity = [1.0, 1.0, 0.5, 0.5, 0.5, 0.5]
    space = parvis.KnobSpace(max_cores=6, core_capacity=capacity)
    assert space.core_capacity == capacity
    rtm = parvis.Manager(space)
    rtm.set_constraint(target_fps=40)
    for _ in range(30):
        k = rtm.next_knobs()
        rtm.observe(k, latency_ms=60.0 / sum(capacity[:k.cores]) + 4.0)
    assert not rtm.training and rtm.next_knobs() == parvis.Knobs(4, 0)
    with pytest.raises(ValueError, match="core_capacity must be empty or have max_cores"):
        bad = parvis.Manager(parvis.KnobSpace(max_cores=6, core_capacity=[1.0, 0.5]))
        bad.set_constraint(target_fps=40)
        for _ in range(30):
            k = bad.next_knobs()
            bad.observe(k, latency_ms=10.0)


def test_python_workload_in_a_scenario():
    class Frames:
        """A workload in Python: 200 ms of work spread over the cores, 10 ms serial."""
        def __init__(self):
            self.calls = 0

        def space(self):
            return parvis.KnobSpace(max_cores=8)

        def run_frame(self, knobs):
            self.calls += 1
            return {"latency_ms": 200.0 / knobs.cores + 10.0}

    w = Frames()
    r = parvis.run_scenario(w, parvis.Scenario([(0.0, 5.0), (30.0, 12.0)], 60.0), policy="rtm")
    assert w.calls == r["frames"] + r["train_frames"] > 100
    tail = [t for t in r["trace"] if t["time_s"] > 45]
    assert tail and all(t["target_fps"] == 12.0 for t in tail)
    # 12 fps needs 200 / c + 10 <= 83.3 ms: c >= 3; the manager settles at the cheapest.
    assert tail[-1]["cores"] == 3
    assert r["tracking_error_excl_overshoot_percent"] < 5


def test_python_workload_errors_propagate():
    class Broken:
        def space(self):
            return parvis.KnobSpace(max_cores=4)

        def run_frame(self, knobs):
            raise ZeroDivisionError("the camera fell off")

    with pytest.raises(ZeroDivisionError, match="camera fell off"):
        parvis.run_scenario(Broken(), parvis.Scenario([(0.0, 5.0)], 10.0))

    class WrongType(Broken):
        def run_frame(self, knobs):
            return "fast"

    with pytest.raises(TypeError, match="latency_ms"):
        parvis.run_scenario(WrongType(), parvis.Scenario([(0.0, 5.0)], 10.0))


def test_runtime_errors():
    with pytest.raises(ValueError, match="unknown manager option"):
        parvis.Manager(parvis.KnobSpace(max_cores=4), relearn_erorr=0.3)
    with pytest.raises(ValueError, match="relearn_error"):
        parvis.Manager(parvis.KnobSpace(max_cores=4), relearn_error=-1)
    m = parvis.Manager(parvis.KnobSpace(max_cores=4))
    with pytest.raises(ValueError):
        m.set_constraint(target_fps=-1)
    m.set_constraint(target_fps=10)
    with pytest.raises(ValueError):
        m.observe(m.next_knobs(), latency_ms=math.nan)
    with pytest.raises(ValueError, match="unknown policy|--policy"):
        parvis.run_scenario(parvis.SimulatedPlatform.builtin(), parvis.Scenario([(0, 1.0)], 5.0),
                            policy="fastest")
    with pytest.raises(ValueError, match="Scenario"):
        parvis.Scenario([(1.0, 1.0)], 5.0)  # the first time must be 0
    with pytest.raises(ValueError):
        parvis.SimulatedPlatform.builtin("no-such-platform")
    with pytest.raises(OSError):
        parvis.SimulatedPlatform.load("/no/such/platform.json")
    assert "xeon-phi" in parvis.builtin_platforms()


def test_simulator_run_frame():
    sim = parvis.SimulatedPlatform.builtin("xeon-phi", seed=5)
    m = sim.run_frame(parvis.Knobs(cores=16, freq_khz=857000))
    assert m["latency_ms"] > 0 and m["energy_j"] > 0 and m["power_w"] > 0
    assert sim.frames == 1 and math.isclose(sim.now_s, m["latency_ms"] / 1000)
    truth = sim.true_point(parvis.Knobs(cores=41, freq_khz=1238000))
    assert 0.5 < truth["fps"] < 1.5


def test_deadline_mode_equals_cli():
    cli = run_cli_json("rtm", "simulate", "--seed", 1, "--deadline-quantile", 0.95)
    c = {p["policy"]: p for p in cli["policies"]}["rtm"]
    sim = parvis.SimulatedPlatform.builtin("xeon-phi", seed=1)
    r = parvis.run_scenario(sim, fig9_scenario(sim, 1), policy="rtm",
                            manager={"deadline_quantile": 0.95})
    assert r["deadline_miss_percent"] == c["deadline_miss_percent"]
    assert r["mean_power_w"] == c["mean_power_w"]
