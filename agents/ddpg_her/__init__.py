"""DDPG + Hindsight Experience Replay as published (Andrychowicz 2017; Plappert 2018)."""
