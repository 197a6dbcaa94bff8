"""``simxr-bench humanoid``: a thin shell over :func:`simxr_bench.sim.mjcf.write_humanoid`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click

from ..sim.humanoid import Humanoid
from ..sim.mjcf import write_humanoid
from ..sim.spec import DEFAULT_SPEC


@click.command("humanoid")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="MJCF file to write.")
@click.option("--no-self-collision", is_flag=True, help="Bodies collide only with the floor.")
def humanoid_command(out: Path, no_self_collision: bool) -> None:
    """Write the MuJoCo humanoid as an MJCF file."""
    spec = replace(DEFAULT_SPEC, self_collision=not no_self_collision)
    write_humanoid(out, spec=spec)
    hum = Humanoid.build(spec=spec)
    m = hum.model
    click.echo(
        f"{out}: {m.nbody - 1} bodies, {m.nu} actuated hinges, {m.nv} dofs, {hum.mass:.1f} kg, "
        f"physics {1 / spec.timestep:.0f} Hz (view: python -m mujoco.viewer --mjcf {out})"
    )
