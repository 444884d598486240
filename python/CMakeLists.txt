# The Python module (docs/python.md): pybind11 from Debian (pybind11-dev), the interpreter's
# headers (python3-dev) and numpy (python3-numpy). Built as build/<preset>/python/parvis/, a
# package usable with PYTHONPATH=build/<preset>/python; `cmake --install` puts it into
# PARVIS_PYTHON_INSTALL_DIR under the prefix.
# NO_EXTRAS: no -flto (link time) and no strip; the libraries keep their own flags.
pybind11_add_module(parvis_python MODULE NO_EXTRAS
  src/module.cc src/convert.cc src/py_executor.cc src/io.cc src/stereo.cc src/features.cc
  src/detect.cc src/runtime.cc src/loop.cc)
target_link_libraries(parvis_python PRIVATE parvis::parvis parvis_warnings)
target_compile_definitions(parvis_python PRIVATE PARVIS_VERSION="${PROJECT_VERSION}")
set(parvis_py_dir ${PROJECT_BINARY_DIR}/python/parvis)
set_target_properties(parvis_python PROPERTIES OUTPUT_NAME _parvis
                      LIBRARY_OUTPUT_DIRECTORY ${parvis_py_dir})
# The pure-Python part and the type stubs, copied beside the extension at build time.
set(parvis_py_files __init__.py __init__.pyi py.typed)
foreach(f ${parvis_py_files})
  add_custom_command(TARGET parvis_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/parvis/${f}
            ${parvis_py_dir}/${f})
endforeach()

# Debian's interpreter looks in <prefix>/lib/python3/dist-packages for /usr/local (and /usr).
set(PARVIS_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where `cmake --install` puts the parvis package, relative to the prefix")
install(TARGETS parvis_python LIBRARY DESTINATION ${PARVIS_PYTHON_INSTALL_DIR}/parvis)
foreach(f ${parvis_py_files})
  install(FILES parvis/${f} DESTINATION ${PARVIS_PYTHON_INSTALL_DIR}/parvis)
endforeach()
