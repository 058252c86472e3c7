"""What a walk means: gait metrics, energetics, the limit cycle and robustness studies."""
