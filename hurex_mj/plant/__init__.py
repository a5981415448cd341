"""Layer 2, plant: the MuJoCo knee with the pneumatics in its step, valves, sensors, knee loads and KneeTwin."""
