"""Studies that run the engines: the paper's parametric sweeps and calibration, the reconciliation of lab, FEM
and DEM, the 2-D plane FEM beside the DEM, the FEM hot spots beside the DEM's first cracks, the damage variants and
the cube / cylinder limit loads. They use compare.lab, fem and dem (and the execution layer), never the
diagnosis."""
