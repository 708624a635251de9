"""What every learner shares: the replay of whole episodes, HER's relabelling sampler, the
normaliser, the critics' TD losses, the networks' inputs, the CVAE as a policy and the training
cycle (Andrychowicz et al. 2017; OpenAI baselines `her/`)."""
