!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 9600
  - - callback
    - - sb3_gaits.callbacks.GaitMonitorCallback
      - sb3_gaits.callbacks.TrainingProgressCallback
  - - clip_range
    - 0.2
  - - ent_coef
    - 0.0
  - - env_kwargs
    - foot_force_scale: 100.0
      physics_dt: 520Hz
  - - gae_lambda
    - 0.95
  - - gamma
    - 0.99
  - - learning_rate
    - 0.0001
  - - max_grad_norm
    - 0.5
  - - max_trajectory_length
    - 300
  - - mirror_coef
    - 0.4
  - - n_envs
    - 2
  - - n_epochs
    - 4
  - - n_steps
    - 25000
  - - n_timesteps
    - 150000000.0
  - - normalize
    - dict(norm_obs=True, norm_reward=False)
  - - policy
    - PDGainLstmPolicy
  - - policy_kwargs
    - dict(optimizer_kwargs=dict(eps=1e-6))
  - - schedule
    - - env_kwargs:
          command_range:
          - - 0.0
            - 1.0
          - - -0.3
            - 0.3
          moving_start_prob: 0.5
          period: 0.6
          speed_error_scale: 1.0
          weights:
            cmd: 1.0
        from: 0
        hyperparams:
          learning_rate: 0.0001
        why: 'moving starts (half the episodes): a policy that only started from rest
          stepped in place for 30M samples and fell whenever it moved; R_cmd weight
          1.0: the walk first moved forward after it rose from 0.5 to 1.0 (37.0M);
          a speed kernel of 1.0 m/s, which does not saturate at rest and took the
          error at 1.5 m/s from 0.174-0.178 to 0.159-0.165; the 0.6 s cycle the agent
          ships with, which shrank the speed''s swing within a stride (0.072-0.095
          to 0.064-0.078 m/s); commands up to 1 m/s while the gait forms; the paper''s
          learning rate (3e-4 collapsed at 12.5M)'
      - env_kwargs:
          command_range:
          - - 0.0
            - 2.0
          - - -0.3
            - 0.3
          moving_start_prob: 0.25
        from: 30000000
        why: the full command range once the robot walks, and fewer moving starts,
          so that more episodes train the start from rest that the bar measures
      - env_kwargs:
          speed_error_scale: 1.25
          weights:
            cmd: 3.0
        from: 50000000
        hyperparams:
          learning_rate: 5.0e-05
        why: 'the agent''s last settings, after which its error at 1.5 m/s went from
          0.159-0.165 to 0.145-0.163 and the bar was met: a stricter speed kernel
          (1.25 m/s) and R_cmd weight 3.0, at a smaller learning rate'
  - - target_kl
    - 0.02
  - - trajectories_per_batch
    - 32
  - - vf_coef
    - 0.5
