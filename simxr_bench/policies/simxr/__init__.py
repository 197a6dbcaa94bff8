"""SimXR: the student network, its configuration, its policy and its spec (:mod:`.spec`)."""
