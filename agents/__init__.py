"""Agents: scripted controllers, DDPG + HER and the CVAE guidance, in JAX."""
