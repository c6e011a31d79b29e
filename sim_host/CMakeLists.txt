# Placeholder: the plant simulator is added by the simulator work.
