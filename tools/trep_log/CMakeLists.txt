# trep-log: info, export, metrics, plot, friction and recover for the MCAP logs (analysis: deploy/experiment).
add_executable(trep-log main.cpp)
target_link_libraries(trep-log PRIVATE trep_experiment trep_log_export CLI11::CLI11)
