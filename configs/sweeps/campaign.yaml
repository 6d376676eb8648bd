# The randomized campaign of configs/campaigns/default.yaml as a sweep: its 100 episodes in 10 shards
# of 10 (every set, filter and nominal of the campaign spec), each shard a trial; the aggregate is
# the campaign's figures table over all shards (aggregate/campaign/figures.md).
#   esocbf-gym sweep configs/sweeps/campaign.yaml --out results/campaign_sweep --num-cpus 2
# Results equal `esocbf-gym campaign --out DIR` run in one process (each run depends only on its key).
description: >
  Randomized safety campaign on PandaObstacle-v0 (5 sets x 4 filters x 2 nominals x 100 episodes),
  sharded by episode.
num_cpus: 1
retries: 1
groups:
  campaign:
    type: campaign
    spec: ../campaigns/default.yaml
    episodes: [0, 100]
    shard_size: 10
