# The paper's section VI reproduction (`esocbf-gym reproduce`) as a sweep: the ESO (no delay) and
# the PESO (input delay) configs as two trials that run side by side.
#   esocbf-gym sweep configs/sweeps/paper.yaml --out results/paper_sweep --num-cpus 2
description: >
  Section VI of the paper: configs/paper_eso.yaml and configs/paper_peso.yaml, one trial each.
num_cpus: 1
groups:
  paper:
    type: reproduce
    configs: [../paper_eso.yaml, ../paper_peso.yaml]
