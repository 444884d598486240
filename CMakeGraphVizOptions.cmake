# Options for `cmake --graphviz=FILE` (scripts/architecture-graph.sh -> docs/architecture.svg):
# the parvis modules, the CLI and the Debian libraries they link; no tests, benchmarks or
# fuzzers (the script configures without them), no per-target files.
set(GRAPHVIZ_GRAPH_NAME "parvis")
set(GRAPHVIZ_GRAPH_HEADER "node [ fontname = \"Helvetica\", fontsize = 11 ];")
set(GRAPHVIZ_GENERATE_PER_TARGET FALSE)
set(GRAPHVIZ_GENERATE_DEPENDERS FALSE)
set(GRAPHVIZ_CUSTOM_TARGETS FALSE)
# parvis_warnings carries compile flags only (no code, no dependency of the API).
set(GRAPHVIZ_IGNORE_TARGETS "^parvis_warnings$")
