# Placeholder: the foundation work replaces this with the real lookup of LCM from .venv.
set(MARV_HAVE_LCM OFF)
