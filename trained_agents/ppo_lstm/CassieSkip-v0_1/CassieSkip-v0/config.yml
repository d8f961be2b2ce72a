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
            - 1.2
          - - -0.3
            - 0.3
          moving_start_prob: 0.25
          speed_error_scale: 1.0
          weights:
            bipedal: 1.5
            cmd: 1.0
        from: 0
        hyperparams:
          learning_rate: 0.0001
        why: 'the hop''s lesson for a gait the walk must leave: E[R_bipedal] weight
          1.5 over R_cmd 1.0 (at the walk''s own weights the hop walked and stood
          for 7.5M samples); the bar''s speeds, 0.5 and 1.0 m/s, inside the commands
          (0 to 1.2 m/s); the walk''s speed kernel of 1.0 m/s and a quarter of the
          episodes starting in motion, as the walk and the hop trained; the paper''s
          learning rate'
      - env_kwargs:
          weights:
            bipedal: 2.0
            cmd: 1.0
        from: 15000000
        why: 'E[R_bipedal] weight 1.5 -> 2.0 (R_cmd stays 1.0): the feet fill the
          skip''s flights with steps. In training the contact agreement gained 0.03
          per 1M samples at 6-8M and 0.008 at 11-14.5M (0.775 at 14.5M, bar 0.9),
          each foot''s duty stayed at 0.53-0.58 from 8M (bar 0.4 +- 0.1), and the
          cycles with two touchdowns per foot fell to 11-16%; the contact strips (`sb3-gaits
          evaluate --contacts`, 1.0 m/s, at 7.75M and 9.75M) show each foot putting
          down a third, weight-bearing stance in its long swing, where the other foot
          should hop across a flight. The hop''s agreement and duty moved within 1.25M
          samples each time its E[R_bipedal] weight rose (0.6 -> 1.0 at 37.0M, ->
          1.5 at 40.5M, docs/training/hop.md)'
      - env_kwargs:
          weights:
            bipedal: 2.0
            cmd: 1.5
        from: 45000000
        until: 47000000
        why: 'R_cmd 1.0 -> 1.5 over 2M samples (E[R_bipedal] 2.0 kept): the skip runs
          slow at 1.0 m/s. Every checkpoint from 42.5M to 44.75M meets the bar on
          its five episodes per speed (seed 0; speed error at 1.0 m/s 0.131-0.147),
          and none of seven judged from 42.5M to 45.0M on five more (seeds from 1000:
          0.151-0.173 at 1.0 m/s, 0.86-0.91 m/s), where the contact agreement (0.95-0.96),
          duty (0.40-0.42) and offset (0.50-0.53) pass with room. The training speed
          error was 0.146-0.155 under stage 0''s weights (R_cmd / E[R_bipedal] 0.67)
          and 0.157-0.179 after stage 1 lowered the ratio to 0.5; the walk''s speed
          error fell when its R_cmd rose (docs/training/walk.md, 97.0M on). A ramp,
          so the contact terms are not outweighed at once'
  - - target_kl
    - 0.02
  - - trajectories_per_batch
    - 32
  - - vf_coef
    - 0.5
