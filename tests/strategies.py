"""Hypothesis strategies shared by the tests: physically sensible robots and states."""

import numpy as np
from hypothesis import strategies as st

import wmrdyn

finite = dict(allow_nan=False, allow_infinity=False)
masses = st.floats(0.1, 100.0, **finite)
inertias = st.floats(0.01, 20.0, **finite)
levers = st.floats(-1.0, 1.0, **finite)
speeds = st.floats(-5.0, 5.0, **finite)
forces = st.floats(-50.0, 50.0, **finite)
angles = st.floats(-10.0, 10.0, **finite)


@st.composite
def bodies(draw):
    return wmrdyn.RigidBody(draw(masses), draw(inertias), (draw(levers), draw(levers)))


def vectors(elements=speeds, size=3):
    return st.lists(elements, min_size=size, max_size=size).map(np.array)
