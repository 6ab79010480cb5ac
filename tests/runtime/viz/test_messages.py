"""Foxglove messages from runtime values: frames, the belief's normalisation, roles' colours."""

from __future__ import annotations

import math

import numpy as np
from acousticdiffusion.runtime.observer import TickView
from acousticdiffusion.runtime.viz import messages as m
from acousticdiffusion.windows.builder import TrackView
from hypothesis import given
from hypothesis import strategies as st
from viz_helpers import decoder

finite = st.floats(-50, 50)


def decoded(msg):  # type: ignore[no-untyped-def]
    """A Foxglove message as its protobuf, decoded with the schema the SDK registers for it."""
    schema = type(msg).get_schema()
    return decoder(schema.name, schema.data).FromString(msg.encode())


@given(finite, finite, st.floats(-math.pi, math.pi), st.lists(st.tuples(finite, finite), min_size=1, max_size=8))
def test_a_path_in_odom_keeps_its_distances_and_starts_at_the_pose_offset(x: float, y: float, yaw: float,
                                                                          pts: list[tuple[float, float]]) -> None:
    p = np.asarray(pts)
    q = m.to_odom((x, y, yaw), p)
    np.testing.assert_allclose(np.hypot(q[:, 0] - x, q[:, 1] - y), np.hypot(p[:, 0], p[:, 1]), atol=1e-9)
    b = np.arctan2(q[:, 1] - y, q[:, 0] - x) - yaw - np.arctan2(p[:, 1], p[:, 0])
    far = np.hypot(p[:, 0], p[:, 1]) > 1e-3
    np.testing.assert_allclose(np.remainder(b[far] + math.pi, 2 * math.pi) - math.pi, 0.0, atol=1e-6)


def test_belief_grids_are_the_policy_normalisation_in_base_link() -> None:
    belief = np.stack([np.full((64, 64), -5.0, np.float32), np.zeros((64, 64), np.float32),
                       np.linspace(0, -60, 64 * 64, dtype=np.float32).reshape(64, 64)])
    belief[1, 3, 7] = 10.0  # the most believed cell: row 3 (y), column 7 (x)
    grids = [decoded(g) for g in m.belief_grids(1.25, belief)]
    cells = [np.frombuffer(g.data, dtype=np.uint8).reshape(64, g.column_count) for g in grids]
    assert [g.frame_id for g in grids] == ["base_link"] * 3 and grids[0].timestamp.nanos == 250_000_000
    assert grids[0].pose.position.x == -8.0 and grids[0].cell_size.x == 0.25 and grids[0].row_stride == 64
    assert (cells[0] == 255).all()  # a flat channel: every cell is the most believed
    assert cells[1][3, 7] == 255 and cells[1][0, 0] == 128 and cells[1].min() == 128  # 10 log-odds below: -0.5
    assert cells[2][0, 0] == 255 and cells[2].min() == 0 and 0 < cells[2][0, 10] < 255


def test_tracks_are_coloured_by_role() -> None:
    tracks = (TrackView(1, 0.5, 0.8, True, 1.0), TrackView(2, -1.0, 0.3, True, 0.4), TrackView(3, 2.0, 0.5, False, 0.0))
    tick = TickView(5, 0.5, (0.0, 0.0, 0.0), tracks, {1: (3.0, 0.9)}, None, 1, None, lambda: np.zeros((3, 2, 2)))
    ent = decoded(m.tracks(tick)).entities[0]
    colours = [(a.color.r, a.color.g, a.color.b, a.color.a) for a in ent.arrows]
    assert colours == [m.PREFERRED, m.ATTRACT, m.NEUTRAL]
    assert ent.texts[0].text == f"#1 speech {m.sigmoid(3.0):.2f} distress 0.90" and ent.texts[2].text == "#3 not recognized"
    j = m.tick_json(tick)
    assert j["preferred_track"] == 1 and j["tracks"][0]["distress"] == 0.9 and j["tracks"][1]["speech"] == -1.0


def test_a_hold_publishes_an_empty_path() -> None:
    assert len(decoded(m.path(1.0, None, np.zeros((0, 2)))).poses) == 0
    path = decoded(m.path(1.0, (1.0, 2.0, 0.0), np.stack([np.arange(16.0), np.zeros(16)], axis=1)))
    assert len(path.poses) == 16 and path.frame_id == "odom"
    assert [p.position.x for p in path.poses] == [1.0 + i for i in range(16)] and path.poses[5].orientation.w == 1.0
