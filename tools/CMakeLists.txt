# Floor 6: command-line tools over everything below.
add_subdirectory(trep_topic)
add_subdirectory(trep_log)
add_subdirectory(live_view)
add_subdirectory(scene)
