"""SAC + HER: a stochastic learner with the exact KL to the CVAE."""
