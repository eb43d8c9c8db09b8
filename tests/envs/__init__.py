"""ps_envs: the tasks, their single and native vector envs, seeding, rendering, SB3."""
