# rl-zoo hyperparameters of MirrorRecurrentPPO (rl-zoo name: ppo_lstm) for every sb3-gaits id.
# "paper" marks a value from Siekmann et al., Sec. V "Training Details"; other values say why.
CassieGait-v0: &paper
  policy: 'PDGainLstmPolicy'        # paper: 2 LSTM layers of 128, linear head, fixed std e^-1
  n_timesteps: !!float 1.5e8        # paper: training ended after 150,000,000 samples
  n_envs: 2                         # one env per core of a 2-core machine
  n_steps: 25000                    # paper: a 50,000-sample buffer (2 envs x 25,000 steps)
  batch_size: 9600                  # unused by trajectory minibatches; 32 x 300 for reference
  trajectories_per_batch: 32        # paper: batches of 32 trajectories ...
  max_trajectory_length: 300        # paper: ... of up to 300 timesteps
  n_epochs: 4                       # paper: 4 epochs per iteration
  learning_rate: !!float 1e-4       # paper: 1e-4 for the actor and the critic
  gamma: 0.99                       # not in the paper; the authors' code used 0.95 to 0.99
  gae_lambda: 0.95                  # not in the paper; the authors' code used 0.95
  clip_range: 0.2                   # PPO default; not in the paper
  ent_coef: 0.0                     # no effect: the std is fixed
  vf_coef: 0.5                      # SB3 default (the paper trains actor and critic separately)
  max_grad_norm: 0.5                # SB3 default; the authors' code clipped at 0.05
  target_kl: 0.02                   # the authors' code stopped an update early at KL 0.02
  mirror_coef: 0.4                  # mirror loss weight of the authors' older code
  # Observations normalized, as the authors did; rewards are already in [0, 1].
  normalize: "dict(norm_obs=True, norm_reward=False)"
  policy_kwargs: "dict(optimizer_kwargs=dict(eps=1e-6))"   # Adam eps of the authors' code
  callback:
    - sb3_gaits.callbacks.GaitMonitorCallback
    # Plain progress lines at rollout ends (true rate and ETA on every vec-env, in a log file too)
    - sb3_gaits.callbacks.TrainingProgressCallback
  # Not the paper: q_frc = 1 - exp(-(|f| / 100 N)^2) instead of the Appendix's |f|^2 / 100
  # (a 10 N scale), under which a foot carrying any share of Cassie's weight scores the same
  # and only a fully unloaded foot earns anything (README, "Trained agents"). --env-kwargs
  # adds to these rather than replacing them.
  env_kwargs:
    foot_force_scale: 100.0
    # Not the paper's 2 kHz: 1/520 s with MuJoCo's implicitfast integrator, 13 physics steps
    # per 40 Hz action, about half the cost of a sample at 1 kHz; the shipped agents (trained
    # at 1 kHz, which their own config.yml keeps) meet their bars at it unchanged
    # (BENCHMARKS.md, "Physics presets"). physics_dt:"'2kHz'" is the paper's setting.
    physics_dt: 520Hz

CassieMultiGait-v0:
  <<: *paper
  # The multi-gait run's recipe (docs/training/multi-gait.md): it starts from the shipped walk
  # agent (sb3-gaits warm-start CKPT DEST --gait multi, then -i DEST/rl_model_0_steps.zip).
  schedule:
    - from: 0
      why: >-
        the hop run's final weights (R_cmd 1.0, E[R_bipedal] 1.5): with the walk's R_cmd 3.0
        the gait terms would weigh too little for the policy to leave its walk; the walk's
        last speed kernel (1.25 m/s)
      env_kwargs:
        speed_error_scale: 1.25
        weights: {cmd: 1.0, bipedal: 1.5}
CassieStand-v0: *paper
CassieWalk-v0: *paper
CassieRun-v0: *paper
CassieHop-v0: *paper
CassieGallop-v0: *paper
CassieSkip-v0: *paper
