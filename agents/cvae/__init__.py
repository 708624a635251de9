"""A conditional VAE over actions, p(a | s, g), and its guidance of DDPG + HER."""
