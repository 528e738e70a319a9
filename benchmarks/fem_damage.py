"""Benchmark: the 20^3 fixed-platen damage run past the peak (issue 7), files and pictures included.

Run by hand:  python benchmarks/fem_damage.py [CASE ...]   (default: brittle paper; CELLS via --cells N)

Cases (``fem.damage.DamageConfig`` overrides):

- ``brittle``: concrete-like fracture energy G_f = 100 J/m^2 and shear retention
  0.03 f_s, up to 300 secant iterations per step (with the default 60 its
  collapse step does not converge and the run stops at the peak); falls below
  50 % of the peak: the timed "run to 50 % post-peak". On 20^3 the fall is one
  snap-back that displacement control cannot trace (reported as such);
- ``paper``: the paper's four numbers as read in ``fem.damage`` (G_f = 8000 J/m^2,
  tau_r = 4.5 MPa): so ductile, and its retained shear strength so high, that the
  force never falls to 50 % of the peak; it runs to ``max_strain`` (5 %).

Target (issue 7, 2-core machine): the run to 50 % post-peak at 20^3 under 5 minutes.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from record import emit

from fem.damage import DamageConfig
from fem.damage_study import run_damage_study
from fem.params import FemConfig

CASES = {
    "brittle": {"fracture_energy_J_per_m2": 100.0, "shear_retention_Pa": 0.03 * 10.5e6, "max_iter": 300},
    "paper": {},
}


def run_case(name: str, cells: int) -> dict:
    config, damage = FemConfig(cells=cells), DamageConfig(**CASES[name])
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        data = run_damage_study(config, damage, Path(out), progress=lambda _: None)
        wall = time.perf_counter() - start
    end = data["end"]
    target = 300.0
    if name == "brittle":
        met = wall < target and end["stop_reason"] == "post_peak"
        print(f"{'':8s} target (run to 50 % post-peak at 20^3 under {target:.0f} s): "
              f"{'MET' if met else 'NOT MET'} ({wall:.1f} s, stop_reason {end['stop_reason']}"
              + ("" if cells == 20 else f"; at {cells}^3, not the target's 20^3") + ")")
    print(f"{'':8s} snap-back steps: {data.get('snap_back_steps') or 'none'}; not converged: "
          f"{data['nonconverged_steps'] or 'none'} (reliable through step {data.get('reliable_after_step')}); "
          f"energy balance residual {data['energy'].get('balance_residual_J', float('nan')):.3g} J of "
          f"{data['energy']['external_work_J']:.3g} J work")
    print(f"{name:8s} {cells}^3: {wall:6.1f} s wall ({data['timings_s']['solve']:.1f} s solve, "
          f"{data['timings_s']['files']:.1f} s files, {data['timings_s']['render']:.1f} s pictures); "
          f"{data['steps']} steps, {data['iterations']} secant iterations (at most {data['iterations_max_per_step']} "
          f"per step; {data['iterations_all_attempts']} with the cut-back attempts), {data['linear_iterations']} CG "
          f"iterations, not converged: {data['nonconverged_steps'] or 'none'}")
    print(f"{'':8s} peak {data['peak']['force_N'] / 1e3:.2f} kN = {data['peak']['nominal_stress_Pa'] / 1e6:.2f} MPa "
          f"at {data['peak']['displacement_m'] * 1e3:.3f} mm; end {end['fraction_of_peak']:.0%} of the peak at "
          f"{end['displacement_m'] * 1e3:.3f} mm ({end['stop_reason']})")
    emit("fem_damage", case=name, cells=cells, wall_s=wall, solve_s=data["timings_s"]["solve"], steps=data["steps"],
         secant_iterations=data["iterations"], peak_force_N=data["peak"]["force_N"],
         end_fraction_of_peak=end["fraction_of_peak"], stop_reason=end["stop_reason"])
    return data


def main(argv: list[str]) -> None:
    cells = 20
    if "--cells" in argv:
        at = argv.index("--cells")
        cells = int(argv[at + 1])
        argv = argv[:at] + argv[at + 2:]
    for name in argv or ["brittle", "paper"]:
        if name not in CASES:
            raise SystemExit(f"case {name!r} is not one of {', '.join(CASES)}")
        run_case(name, cells)


if __name__ == "__main__":
    main(sys.argv[1:])
