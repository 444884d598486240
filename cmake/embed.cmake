# Writes OUT: a header defining `inline constexpr const char* NAME = R"(...)";` from IN, so the
# built-in platform files are part of the binary (no data directory needed at run time).
# NAMESPACE (optional, default parvis::rtm::embedded) is the namespace of NAME.
if(NOT DEFINED NAMESPACE)
  set(NAMESPACE parvis::rtm::embedded)
endif()
file(READ "${IN}" content)
file(WRITE "${OUT}" "// Generated from ${IN} by cmake/embed.cmake; do not edit.\n#pragma once\nnamespace ${NAMESPACE} {\ninline constexpr const char* ${NAME} = R\"parvis_json(${content})parvis_json\";\n}\n")
