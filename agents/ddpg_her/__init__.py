"""DDPG + Hindsight Experience Replay as published (Andrychowicz et al. 2017; Plappert et al. 2018)."""
