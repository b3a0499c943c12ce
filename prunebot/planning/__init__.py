"""Planning: the robot model, inverse kinematics and (later) cut ordering, transits and timing."""
