"""Pictures of the stresses under the surface (issue 13) for docs/subsurface.md.

1. The paper's Hertz case (128 x 128 patches, FFT): the von Mises stress in the
   plane of symmetry y = 0, frictionless (steel on steel, body 2) and sliding along
   x with mu = 0.5 (body 2 rigid as in the paper's friction case: body 1's stresses).
2. The tilted roller of Fig. 10 (slope 0.003, singular edge elements, 64 x 256
   patches): the von Mises stress in the plane x = 0 along the axis near the
   loaded end y = -l.

    python scripts/subsurface_figures.py [--outdir docs]
"""

import argparse
import os

import harness
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def volume_plane(scene, result, depths, axis, index):
    """von Mises on the plane through patch row (axis "x": x-row ``index``) or column (axis "y") at
    ``depths``."""
    from contactpetsc.subsurface import surface_pressure
    from contactpetsc.subsurface.derived import von_mises
    from contactpetsc.subsurface.volume import StressLayers

    settings = scene.subsurface
    body = (scene.body1, scene.body2)[settings.body - 1]
    shear = (0.0, 0.0)
    if scene.friction.coefficient > 0:
        cos_t, sin_t = scene.friction.direction_vector
        sign = 1.0 if settings.body == 2 else -1.0
        shear = (
            sign * scene.friction.coefficient * cos_t,
            sign * scene.friction.coefficient * sin_t,
        )
    layers = StressLayers(
        scene.grid, result.comm, body.poisson_ratio, surface_pressure(result), shear
    )
    rows = []
    for z in depths:
        field = von_mises(layers(float(z)))
        rows.append(field[:, index] if axis == "y" else field[index, :])
    return np.array(rows)


def main():
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--outdir", default=os.path.join(ROOT, "docs"))
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpi4py import MPI

    from contactpetsc.builders import RIGID, STEEL, build, hertz, roller
    from contactpetsc.solver import solve

    comm = MPI.COMM_SELF
    depths = np.linspace(0.0, 2.5, 101)
    figure, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, (mu, title) in zip(
        axes, ((0.0, "frictionless"), (0.5, "sliding along +x, mu = 0.5")), strict=True
    ):
        data = hertz(
            128,
            body1=STEEL,
            body2=RIGID if mu else STEEL,
            solver={"operator": "fft"},
            friction={"coefficient": mu, "compare_frictionless": False} if mu else None,
        )
        data["subsurface"] = {"depth": 2.5, "layers": 101, "fields": ["von_mises"]}
        scene = build(data)
        result = solve(scene, comm=comm)
        column = int(np.argmin(np.abs(scene.grid.y)))
        plane = volume_plane(scene, result, depths, "y", column)
        p0 = result.summary.normal.max_pressure
        image = ax.pcolormesh(scene.grid.x, depths, plane / p0, shading="auto", cmap="viridis")
        ax.contour(
            scene.grid.x,
            depths,
            plane / p0,
            levels=[0.3, 0.4, 0.5, 0.6],
            colors="w",
            linewidths=0.6,
        )
        peak = np.unravel_index(int(np.argmax(plane)), plane.shape)
        ax.plot(scene.grid.x[peak[1]], depths[peak[0]], "r+", ms=10)
        ax.set_title(
            f"Hertz case, {title}: max {plane.max() / p0:.3f} p0 at z = {depths[peak[0]]:.2f} mm",
            fontsize=9,
        )
        ax.set_xlabel(f"x (mm), plane y = {scene.grid.y[column]:.3f} mm")
        ax.set_xlim(-4, 4)
        figure.colorbar(image, ax=ax, label="von Mises / p0")
    axes[0].set_ylabel("depth z (mm)")
    axes[0].invert_yaxis()
    figure.tight_layout()
    figure.savefig(os.path.join(args.outdir, "subsurface_hertz.png"), dpi=110)
    plt.close(figure)

    data = roller(
        64, 256, size_x=4.0, edge_elements="singular", slope=0.003, solver={"operator": "fft"}
    )
    data["subsurface"] = {"depth": 1.5, "layers": 76, "fields": ["von_mises"]}
    scene = build(data)
    result = solve(scene, comm=comm)
    depths = np.linspace(0.0, 1.5, 76)
    row = int(np.argmin(np.abs(scene.grid.x)))
    plane = volume_plane(scene, result, depths, "x", row)
    figure, ax = plt.subplots(figsize=(8, 3.6))
    image = ax.pcolormesh(scene.grid.y, depths, plane, shading="auto", cmap="magma")
    figure.colorbar(image, ax=ax, label="von Mises (MPa)")
    length = scene.geometry.length
    ax.set_xlim(-length / 2, -length / 2 + 3.0)
    ax.invert_yaxis()
    ax.set_xlabel("y (mm) along the axis from the loaded end y = -l, plane x = 0")
    ax.set_ylabel("depth z (mm)")
    peak = np.unravel_index(int(np.argmax(plane)), plane.shape)
    ax.set_title(
        f"Tilted roller (Fig. 10, slope 0.003), singular ends: max {plane.max():.0f} MPa at y = "
        f"{scene.grid.y[peak[1]]:.3f} mm, z = {depths[peak[0]]:.3f} mm",
        fontsize=9,
    )
    figure.tight_layout()
    figure.savefig(os.path.join(args.outdir, "subsurface_roller.png"), dpi=110)
    print(
        "wrote",
        os.path.join(args.outdir, "subsurface_hertz.png"),
        os.path.join(args.outdir, "subsurface_roller.png"),
    )


if __name__ == "__main__":
    main()
