# The Python extension murk._murk (pybind11) over murk_lib.
#
# In a plain CMake build the extension is placed next to a copy of the
# python/murk package in ${CMAKE_BINARY_DIR}/python/murk, so adding
# ${CMAKE_BINARY_DIR}/python to sys.path (bootstrap writes a .pth file into
# the venv) makes `import murk` work without pip. Under scikit-build-core
# (pip install .) the package and the extension are installed into
# site-packages/murk.

# Prefer Debian's interpreter (the one the venv is made from) unless the caller
# chose one: the python3 first on PATH may be another installation.
if(NOT DEFINED Python_EXECUTABLE AND NOT SKBUILD AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter for the murk module")
endif()
find_package(Python 3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

# NO_EXTRAS: no -flto (murk_lib is not LTO-built, so it would only cost link
# time in CI) and no stripping.
pybind11_add_module(_murk MODULE NO_EXTRAS src/murk_module.cpp)
target_link_libraries(_murk PRIVATE murk_lib)

set(MURK_PY_PKG_DIR ${CMAKE_BINARY_DIR}/python/murk)
set_target_properties(_murk PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MURK_PY_PKG_DIR})

# Copy the pure-Python part of the package next to the extension.
set(MURK_PY_FILES __init__.py _murk.pyi py.typed sequence.py cluster.py flip.py runs.py report.py config.py sweep.py stability.py preview_png.py preview.py usd.py)
set(MURK_PY_OUTPUTS)
foreach(f IN LISTS MURK_PY_FILES)
  add_custom_command(
    OUTPUT ${MURK_PY_PKG_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/murk/${f} ${MURK_PY_PKG_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/murk/${f}
    COMMENT "Copying python/murk/${f}")
  list(APPEND MURK_PY_OUTPUTS ${MURK_PY_PKG_DIR}/${f})
endforeach()
add_custom_target(murk_python_files ALL DEPENDS ${MURK_PY_OUTPUTS})
add_dependencies(_murk murk_python_files)

# The isolated VDB reader (tools/vdb_read) beside the extension, where the
# module looks for it: a fork of Python with TBB workers running must not read.
add_dependencies(_murk murk-vdb-read)
add_custom_command(TARGET _murk POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different $<TARGET_FILE:murk-vdb-read> ${MURK_PY_PKG_DIR}/
  COMMENT "Copying murk-vdb-read into the Python package")

if(SKBUILD)
  install(TARGETS _murk LIBRARY DESTINATION murk)
  install(PROGRAMS $<TARGET_FILE:murk-vdb-read> DESTINATION murk)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/murk/ DESTINATION murk
          FILES_MATCHING PATTERN "*.py" PATTERN "*.pyi" PATTERN "py.typed")
endif()
