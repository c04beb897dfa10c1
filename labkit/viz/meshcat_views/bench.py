"""The bench of section 4.1 in meshcat: the table, the pick area, the bin, and the produce on it."""

from __future__ import annotations

import numpy as np

from labkit._validate import as_poses
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.dh import trans
from labkit.viz._meshcat import g
from labkit.viz.geometry import colour_from_rgba, material, meshcat_from_urdf_cylinder
from labkit.viz.meshcat_views.scene import draw_line, move_grid

__all__ = ["show_bench", "show_produce", "BIN_COLOUR"]

#: Colour of the bin (the table takes the rig's own colour).
BIN_COLOUR = 0x5973A0


def _layout_value(layout, name):
    return layout[name] if isinstance(layout, dict) else getattr(layout, name)


def show_bench(vis, layout=None, path: str = "bench"):
    """The bench of section 4.1: the table, the pick area's outline and the bin (the delivery
    station).

    Parameters
    ----------
    layout : labkit.sim.BenchLayout or dict, optional
        ``table_z``, ``bin_centre``, ``bin_half``, ``bin_wall`` (a recording's ``meta["layout"]``
        works); default the rig's layout. ``pick_area`` is outlined when given.

    Examples
    --------
    >>> from labkit.viz import static_visualizer, scene_paths
    >>> vis = static_visualizer()
    >>> show_bench(vis, dict(table_z=-0.3, bin_centre=(0.06, 0.4), bin_half=0.1, bin_wall=0.07))
    >>> [p for p in scene_paths(vis) if "bin" in p][:2]
    ['/meshcat/bench/bin/floor', '/meshcat/bench/bin/wall0']
    """
    # the table and bin as the rig builds them (bench.TABLE_CENTRE is in the world frame, whose x
    # and y are the base frame's)
    from labkit.sim.bench.layout import (
        BIN_THICKNESS,
        DEFAULT_LAYOUT,
        TABLE_CENTRE,
        TABLE_HALF,
        TABLE_RGBA,
    )

    layout = DEFAULT_LAYOUT if layout is None else layout
    try:
        z = float(_layout_value(layout, "table_z"))
        cx, cy = (float(v) for v in _layout_value(layout, "bin_centre"))
        hb, wall = (
            float(_layout_value(layout, "bin_half")),
            float(_layout_value(layout, "bin_wall")),
        )
    except (KeyError, AttributeError, TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"a bench layout needs table_z, bin_centre (x, y), bin_half and bin_wall: {exc}"
        ) from None
    node = vis[path]
    node.delete()
    tx, ty, tz = TABLE_HALF
    move_grid(vis, z - 2 * tz - 1e-3)  # under the table top, not through it
    node["table"].set_object(
        g.Box([2 * tx, 2 * ty, 2 * tz]), material(colour_from_rgba(TABLE_RGBA)[0])
    )
    node["table"].set_transform(trans(TABLE_CENTRE[0], TABLE_CENTRE[1], z - tz))
    t = BIN_THICKNESS
    walls = [
        ((2 * (hb + t), 2 * t, wall), (0, hb + t)),
        ((2 * (hb + t), 2 * t, wall), (0, -hb - t)),
        ((2 * t, 2 * hb, wall), (hb + t, 0)),
        ((2 * t, 2 * hb, wall), (-hb - t, 0)),
    ]
    b = node["bin"]
    for k, (size, (ox, oy)) in enumerate(walls):
        b[f"wall{k}"].set_object(g.Box(list(size)), material(BIN_COLOUR))
        b[f"wall{k}"].set_transform(trans(cx + ox, cy + oy, z + wall / 2))
    b["floor"].set_object(g.Box([2 * hb, 2 * hb, t]), material(BIN_COLOUR))
    b["floor"].set_transform(trans(cx, cy, z + t / 2))
    area = (
        layout.get("pick_area") if isinstance(layout, dict) else getattr(layout, "pick_area", None)
    )
    if area is not None:
        x0, x1, y0, y1 = (float(v) for v in area)
        pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        draw_line(node["pick_area"], np.column_stack([pts, np.full(5, z + 0.001)]), colour=0x2CA02C)


def _item_object(item: dict):
    """A produce item of a recording's ``meta["items"]``: a sphere, or a capsule along local z."""
    try:
        shape, r = item["shape"], float(item["radius"])
        colour, opacity = colour_from_rgba(item.get("rgba", (0.2, 0.6, 0.2, 1.0)))
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"a produce item needs shape, radius and rgba, got {item!r}: {exc}"
        ) from None
    mat = material(colour, opacity)
    if shape == "sphere":
        return [("body", g.Sphere(r), mat, np.eye(4))]
    L = float(item.get("length", 0.0))
    return [
        ("body", g.Cylinder(L, r), mat, meshcat_from_urdf_cylinder(np.eye(4))),
        ("cap0", g.Sphere(r), mat, trans(0, 0, L / 2)),
        ("cap1", g.Sphere(r), mat, trans(0, 0, -L / 2)),
    ]


def show_produce(vis, items, T_B_items, path: str = "produce") -> list:
    """Produce (peppers as capsules, round items as spheres) at poses ``T_B_items`` (M, 4, 4) in
    the base frame.

    ``items`` is a list of dicts with ``name``, ``shape`` ('capsule' along local z, or 'sphere'),
    ``radius``, ``length`` and ``rgba``, as in a recording's ``meta["items"]``. Returns the item
    nodes.
    """
    T = as_poses(T_B_items, "T_B_items")
    if T.ndim != 3 or T.shape[0] != len(items):
        raise ShapeError(f"expected one pose per item, shape ({len(items)}, 4, 4), got {T.shape}")
    root = vis[path]
    root.delete()
    nodes = []
    for k, (item, Tk) in enumerate(zip(items, T)):
        node = root[f"{k}_{item.get('name', 'item')}"]
        for name, geom, mat, T_local in _item_object(item):
            node[name].set_object(geom, mat)
            node[name].set_transform(T_local)
        node.set_transform(Tk)
        nodes.append(node)
    return nodes
