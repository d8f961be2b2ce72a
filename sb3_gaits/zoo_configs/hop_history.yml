# The shipped hop agent's training history (trained_agents/ppo_lstm/CassieHop-v0_1, 60.75M hop
# samples), as a schedule: every change of its kept lineage at the sample count it was made at
# (docs/training/notebook.md, "hop"; discarded branches are not here). It starts from the walk
# run's 86.5M checkpoint (git show 4a1b5ca:training_runs/walk/rl_model_86500000_steps.zip, and its
# rl_model_vecnormalize_86500000_steps.pkl), moved to hop:
#   sb3-gaits warm-start rl_model_86500000_steps.zip logs/hop_start --gait hop
#   python -m sb3_gaits.train --gait hop --conf-file zoo_configs/hop_history.yml \
#       --vec-env actor-workers -i logs/hop_start/rl_model_0_steps.zip -n 60750000
CassieHop-v0:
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
  # and only a fully unloaded foot earns anything (docs/training/walk.md, "Foot-force scale"). --env-kwargs
  # adds to these rather than replacing them.
  schedule:
    - from: 0
      why: the walk's env settings at 86.5M, but commands vx ~ U[0, 1] m/s
      env_kwargs:
        physics_dt: 1kHz
        foot_force_scale: 100.0
        command_range: [[0.0, 1.0], [-0.3, 0.3]]
        weights: {cmd: 1.0}
        moving_start_prob: 0.25
      hyperparams: {learning_rate: 1.0e-4}
    - from: 7_500_000
      why: the paper's R_cmd weight, 0.3, so that the gait terms weigh more
      env_kwargs: {weights: {cmd: 0.3}}
    - from: 17_250_000
      why: E[R_bipedal] weight 0.4 -> 0.6
      env_kwargs: {weights: {cmd: 0.3, bipedal: 0.6}}
    - from: 21_750_000
      why: a smaller learning rate, 5e-5
      hyperparams: {learning_rate: 5.0e-5}
    - from: 25_000_000
      why: R_cmd weight 0.3 -> 0.5
      env_kwargs: {weights: {cmd: 0.5, bipedal: 0.6}}
    - from: 28_500_000
      why: a third of the episodes commanded backwards, vx ~ U[-0.5, 1.0] m/s
      env_kwargs: {command_range: [[-0.5, 1.0], [-0.3, 0.3]]}
    - from: 31_000_000
      why: R_cmd weight 0.5 -> 1.0
      env_kwargs: {weights: {cmd: 1.0, bipedal: 0.6}}
    - from: 37_000_000
      why: E[R_bipedal] weight 0.6 -> 1.0
      env_kwargs: {weights: {cmd: 1.0, bipedal: 1.0}}
    - from: 40_500_000
      why: E[R_bipedal] weight 1.0 -> 1.5
      env_kwargs: {weights: {cmd: 1.0, bipedal: 1.5}}
    - from: 44_750_000
      why: a quarter of the episodes commanded to stand still instead of a tenth
      env_kwargs: {zero_command_prob: 0.25}
    - from: 54_000_000
      why: half of them, since every criterion still failing was under a zero command
      env_kwargs: {zero_command_prob: 0.5}
