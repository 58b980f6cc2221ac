# trep-log: info, export, metrics, plot, friction, recover and play for the MCAP logs (analysis: deploy/experiment).
add_executable(trep-log main.cpp play.cpp)
target_link_libraries(trep-log PRIVATE trep_experiment trep_log_export trep_dds trep_inspect CLI11::CLI11)
