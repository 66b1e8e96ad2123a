add_executable(murk murk/main.cpp)
target_link_libraries(murk PRIVATE murk_lib)
