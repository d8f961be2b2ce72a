# The shipped walk agent's training history (trained_agents/ppo_lstm/CassieWalk-v0_1, 108.0M
# samples), as a schedule: every change of its kept lineage at the sample count it was made
# at (docs/training/notebook.md, "walk"; branches that were discarded are not here). Replay it with
#   python -m sb3_gaits.train --gait walk --conf-file zoo_configs/walk_history.yml \
#       --vec-env actor-workers -n 108000000
# Stage 0 pins what the zoo config has changed since: the run began at the paper's 2 kHz, the
# paper's 10 N force scale and a 0.8 s walk cycle. Not expressible here: the first 2.0M samples
# ran with --vec-env subproc (the same algorithm, slower), and the run was resumed from the
# 97.0M checkpoint after a stop at 97.25M (the 0.25M in between are not part of the agent).
CassieWalk-v0:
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
      why: the paper's settings as they were then
      env_kwargs: {physics_dt: 2kHz, foot_force_scale: 10.0, period: 0.8}
      hyperparams: {learning_rate: 1.0e-4}
    - from: 2_500_000
      why: a larger learning rate while episodes were still short (80 steps)
      hyperparams: {learning_rate: 3.0e-4}
    - from: 6_750_000
      why: q_frc with a 100 N scale, so that a foot carrying part of the weight scores less
      env_kwargs: {foot_force_scale: 100.0}
    - from: 7_500_000
      why: 1 kHz physics, 1.8x the training rate
      env_kwargs: {physics_dt: 1kHz}
    - from: 12_500_000
      why: back to the paper's rate after a resume at 3e-4 collapsed
      hyperparams: {learning_rate: 1.0e-4}
    - from: 30_000_000
      why: slower commands, vx ~ U[0, 1] m/s, while the gait formed
      env_kwargs: {command_range: [[0.0, 1.0], [-0.3, 0.3]]}
    - from: 32_000_000
      why: R_cmd weight 0.3 -> 0.5
      env_kwargs: {weights: {cmd: 0.5}}
    - from: 33_500_000
      why: half of the episodes start moving
      env_kwargs: {moving_start_prob: 0.5}
    - from: 37_000_000
      why: R_cmd weight 0.5 -> 1.0
      env_kwargs: {weights: {cmd: 1.0}}
    - from: 53_250_000
      why: faster commands, vx ~ U[0, 1.6] m/s
      env_kwargs: {command_range: [[0.0, 1.6], [-0.3, 0.3]]}
    - from: 65_500_000
      why: a smaller learning rate, 5e-5
      hyperparams: {learning_rate: 5.0e-5}
    - from: 67_250_000
      why: the full command range again, vx ~ U[0, 2] m/s
      env_kwargs: {command_range: [[0.0, 2.0], [-0.3, 0.3]]}
    - from: 77_500_000
      why: a quarter of the episodes start moving
      env_kwargs: {moving_start_prob: 0.25}
    - from: 86_500_000
      why: a 0.6 s cycle instead of 0.8 s
      env_kwargs: {period: 0.6}
    - from: 97_000_000
      why: a stricter speed kernel (0.5 -> 1.0 m/s) and R_cmd weight 1.0 -> 2.0
      env_kwargs: {speed_error_scale: 1.0, weights: {cmd: 2.0}}
    - from: 102_000_000
      why: speed kernel 1.0 -> 1.25 m/s and R_cmd weight 2.0 -> 3.0; the bar was met at 106.0M
      env_kwargs: {speed_error_scale: 1.25, weights: {cmd: 3.0}}
