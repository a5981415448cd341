"""Layer 3, tasks: what the knee should do: trajectories, references (with ReferenceSample) and measured gait."""
