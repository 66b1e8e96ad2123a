add_executable(murk murk/main.cpp murk/display.cpp)
target_link_libraries(murk PRIVATE murk_lib)
# Where the commands written in Python (sweep, stability, FLIP in compare,
# --scheduler) look for the source tree's .venv when MURK_PYTHON is unset.
target_compile_definitions(murk PRIVATE MURK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
