"""
A parameter sweep into a Zarr store
===================================

``wmrdyn.sweep`` runs one scenario over a design of parameters, here the lecture's robot under its
constant force with every combination of 9 positions x_bc of its centroid along B's x axis and 7
initial yaw rates, chunk by chunk on a Dask cluster, into a Zarr store that ``xarray.open_zarr`` reads
(needs ``pip install 'wmrdyn[sweep]'``). Where the centroid sits decides how the spin carries the robot
aside. A sweep interrupted or with a worker killed resumes where it stopped, from the same call. The
same runs from the command line as ``wmrdyn sweep centroid.toml --out centroid.zarr``.

This sweep is small, so it runs on a Dask cluster inside this process (one worker thread) and on the
NumPy twin of the kernels (``backend="numpy"``: the same numbers, no compile). A large one would take
``workers=N`` processes, or a running cluster's ``scheduler=`` address, and the compiled kernels.
"""

import tempfile
from pathlib import Path

import distributed
import matplotlib.pyplot as plt
import xarray as xr

import wmrdyn
from wmrdyn.io.scenario import template, tomllib

design = tomllib.loads(template("rigid-body"))  # the default scenario, as a dict
design["simulation"].update(duration=2.0, dt=0.005)  # short, and RK4 at 5 ms is ample here
design["sweep"] = {
    "robot.centroid[0]": {"linspace": [-0.2, 0.2, 9]},  # x_bc [m]: one entry of a vector key
    "initial.velocity[2]": {"linspace": [0.0, 3.0, 7]},  # r [rad/s]
}

store = Path(tempfile.mkdtemp()) / "centroid.zarr"
with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
    run = wmrdyn.sweep(design, store, client=client, backend="numpy")
print(run)

ds = xr.open_zarr(store)
print(list(ds.data_vars))  # final_pose, final_velocity, ..., done, checksum
grid = ds.set_index(sample=["robot.centroid[0]", "initial.velocity[2]"]).unstack("sample")
y = grid.final_pose.sel(pose_component="y")
y.attrs.update(long_name="final y", units="m")
fig, ax = plt.subplots(figsize=(6, 4))
y.plot(x="robot.centroid[0]", y="initial.velocity[2]", ax=ax, cmap="coolwarm")
ax.set(xlabel="x_bc [m]", ylabel="initial r [rad/s]", title="final y after 2 s [m]")
fig.tight_layout()
