# Placeholder: message generation with lcm_wrap_types is added by the foundation work.
