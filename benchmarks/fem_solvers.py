"""Benchmark: linear solvers on the fixed-platen cube (the figures quoted in fem/linsolve.py).

Run by hand:  python benchmarks/fem_solvers.py
"""

from __future__ import annotations

import time

from record import emit

from fem.elasticity import assemble
from fem.mesh import cube_mesh
from fem.platens import solve_condition

CASES = [(10, "direct"), (10, "cg"), (10, "amg"), (20, "direct"), (20, "cg"), (20, "amg"), (40, "cg"), (40, "amg")]


def main() -> None:
    systems = {}
    for cells, method in CASES:
        if cells not in systems:
            start = time.perf_counter()
            systems[cells] = assemble(cube_mesh(0.05, cells), 3.269e9, 0.2)
            print(f"{cells}^3: assembly {time.perf_counter() - start:.2f} s, {systems[cells].K.shape[0]} dofs")
        start = time.perf_counter()
        info = solve_condition(systems[cells], "fixed", 5e-5, method=method).solves[0]
        wall = time.perf_counter() - start
        print(f"    {method:6s} {wall:6.2f} s, {info.iterations:4d} iterations, "
              f"relative residual {info.relative_residual:.1e}")
        emit("fem_solvers", cells=cells, method=method, dofs=int(systems[cells].K.shape[0]), wall_s=wall,
             iterations=info.iterations, relative_residual=info.relative_residual)


if __name__ == "__main__":
    main()
