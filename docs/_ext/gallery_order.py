"""The order of the gallery's examples (sphinx-gallery's ``within_subsection_order``): from one robot to
the tools around it, as a reader would go. An example not named here comes after these, by file name."""

ORDER = (
    "plot_rigid_body.py",
    "plot_robot_types.py",
    "plot_batch.py",
    "plot_slip.py",
    "plot_motors.py",
    "plot_urdf.py",
    "plot_tracking.py",
    "plot_lqr.py",
    "plot_identification.py",
    "plot_log_replay.py",
    "plot_sweep.py",
    "plot_envs.py",
    "plot_learning.py",
)


class ExampleOrder:
    """Sort key of an example's file name: its place in :data:`ORDER`."""

    def __init__(self, src_dir):
        self.src_dir = src_dir

    def __call__(self, filename):
        return (ORDER.index(filename), "") if filename in ORDER else (len(ORDER), filename)
