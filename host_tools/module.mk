# host_tools: the Python package rig_host and its CLI `rig` (host_tools/README.md). Installed
# editable into .venv by scripts/bootstrap.sh (pyproject.toml); nothing to compile here.

# sources for the format and lint checks
PY_SOURCE_DIRS += host_tools
