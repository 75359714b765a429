# An alias inside the node it names: a tree without end (it crashed cyclo).
study: alias_cycle
case: ../../../studies/cases/paper.yaml
sweep: &s
  - list: *s
