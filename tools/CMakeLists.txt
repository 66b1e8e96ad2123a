add_executable(murk murk/main.cpp murk/display.cpp)
target_link_libraries(murk PRIVATE murk_lib)
# Where the commands written in Python (sweep, stability, FLIP in compare,
# --scheduler) look for the source tree's .venv when MURK_PYTHON is unset.
target_compile_definitions(murk PRIVATE MURK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The isolated VDB reader (issue 14): a fresh process that reads an untrusted
# file before murk does. Found next to the binary or library that needs it
# (murk, the tests, the Python module, which gets a copy).
add_executable(murk-vdb-read vdb_read/main.cpp)
target_link_libraries(murk-vdb-read PRIVATE murk_lib)
add_dependencies(murk murk-vdb-read)
