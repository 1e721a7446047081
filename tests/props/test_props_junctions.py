"""Prop junctions as smooth as the motion they join (runtime/blend_window.h):
into a bridge or a prop patch the junction's offset decays over a window
chosen from its size, so the acceleration the blend adds stays within the
library motion's own. Measured with the runtime's statistics per segment
kind (simulate --json motion.kinds), before foot locking (the blend alone):
the prop four times on a 16 x 14 floor, 300 characters, 60 s, seed 1.
Before (one fixed 0.07 s half-life) the climb box's bridges reached x2.9 of
the source's p99.9 junction acceleration and its patch joins x2.6.

The hurdle (#19): its patch joins meet offsets of 90 degrees at the knee
(the SFU run-up against a walk frame); the velocity offset, taken as the raw
difference of the turns (w_old - w_new), left a velocity jump there (patch
joins x2.44, bridges x1.59, as written, 600 characters x 120 s). It is now
matched through the offset (blend_window.h offset_rate_for_turn)."""
from __future__ import annotations

import pytest

import motionpatch as mp
from props_fixtures import props_library, real_tile  # noqa: F401  (fixtures)

PLACEMENTS = [(6.4, 6.4, 0.3), (19.2, 6.4, -1.2), (6.4, 16.0, 2.0), (19.2, 16.0, -2.6)]


def kinds(lib, name, characters=300, seconds=60, **params):
    layout = mp.Layout.grid(16, 14)
    for i, (x, y, yaw) in enumerate(PLACEMENTS):
        layout.add_prop(f"{name} {i}", name, x, y, yaw)
    crowd = mp.Crowd(lib, layout, characters=characters, seed=1, measure=True, **params)
    stats = crowd.simulate(seconds, poses=False).stats
    assert stats["dead_ends"] == 0
    return stats["motion"]["kinds"]


@pytest.mark.parametrize("name", ["sit_box", "climb_box"])
def test_prop_junction_acceleration_within_the_source(props_library, name):
    lib = props_library[0]
    k = kinds(lib, name)
    for kind in ("bridges", "patches"):
        blend = k[kind]["unlocked"]
        assert blend["junction_accel"]["count"] >= 10, f"{name}: too few {kind} junctions to measure"
        print(f"{name} {kind}: {blend['junction_accel']['count']} junction frames, accel p99.9 "
              f"x{blend['junction_accel_p999_ratio']:.2f}, step p99.9 x{blend['junction_step_p999_ratio']:.2f}")
        assert blend["junction_accel_p999_ratio"] <= 1.5, (name, kind, blend["junction_accel_p999_ratio"])
        assert blend["junction_step_p999_ratio"] <= 1.5, (name, kind, blend["junction_step_p999_ratio"])


def test_hurdle_bridge_locking_adds_no_pops(props_library):
    """Foot locking at bridge starts (#19): at a bridge-out start the blend
    carries a foot the new source frame has planted fast; a lock starting
    there stopped it within a frame (0.25 m/frame^2 pops, locked bridge
    accel p99.9 x3.4 of the source against x1.2 unlocked). Locks now start
    only where the shown ankle is slow."""
    k = kinds(props_library[0], "hurdle")["bridges"]
    locked, unlocked = k["output"]["junction_accel_p999_ratio"], k["unlocked"]["junction_accel_p999_ratio"]
    print(f"hurdle bridges accel p99.9: locked x{locked:.2f}, unlocked x{unlocked:.2f}")
    assert locked <= 1.5 * unlocked, (locked, unlocked)


def test_hurdle_junctions_match_velocity_through_large_offsets(props_library):
    """The hurdle's prop junctions within x1.5 of the source, as written and
    before locking (the old velocity offset: patch joins x2.44, bridges x1.59;
    with 300 characters x 60 s the worst join is not met, hence the longer run)."""
    k = kinds(props_library[0], "hurdle", characters=600, seconds=120)
    for kind in ("bridges", "patches"):
        for version in ("output", "unlocked"):
            m = k[kind][version]
            assert m["junction_accel"]["count"] >= 30, f"hurdle: too few {kind} junctions to measure"
            print(f"hurdle {kind} {version}: {m['junction_accel']['count']} junction frames, accel p99.9 "
                  f"x{m['junction_accel_p999_ratio']:.2f}")
            assert m["junction_accel_p999_ratio"] <= 1.5, (kind, version, m["junction_accel_p999_ratio"])
