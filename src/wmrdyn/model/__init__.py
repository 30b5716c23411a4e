"""The model: the rigid body of the lecture (planar and 6-DOF), its kinematics and its exact motions."""
