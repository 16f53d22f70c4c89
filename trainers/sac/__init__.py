"""Parameter-shared soft actor-critic: the learner (the update), its configuration and presets,
the replay buffer, the temperature schedule, assembling a run, the training loop and the `train`
command, and the CleanRL-style reference update."""
