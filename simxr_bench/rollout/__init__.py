"""Rollouts, one floor below training and evaluation (both use them; they use neither):
an imitator through one reference motion (:mod:`.imitator`), a method's policy through
dataset sequences in batched environments (:mod:`.policy`), which training sequence an
episode starts on (:mod:`.sampler`) and DAgger's aggregated data (:mod:`.replay`)."""
