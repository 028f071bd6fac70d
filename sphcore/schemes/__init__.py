"""The three schemes of the paper (sec. V, VI, VII), registered by name."""
from __future__ import annotations


def solve(p, kernel, ext, scene, progress=None):
    """Run scheme p.scheme and return its RunResult."""
    from . import column, continuous, eulerian

    if p.scheme == "lagrangian":
        if p.model == "rows":  # exact reduction of the particle solver for this scene
            from . import lagrangian_rows

            return lagrangian_rows.solve(p, kernel, ext, scene, progress)
        from . import lagrangian

        return lagrangian.solve(p, kernel, ext, scene, progress)
    builder = {"continuous": continuous, "eulerian": eulerian}[p.scheme]
    op = builder.build(p, kernel, ext, scene)
    # TAK is singular on the wall node once a slip appears (sec. III.D): first step only.
    first_step_only = p.scheme == "continuous" and ext.singular_at_wall
    return column.solve(op, p, scene, ext, first_step_only, progress)
