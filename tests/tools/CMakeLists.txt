# The tools of tools/ (trep-topic and trep-log are tested from integration/).
add_subdirectory(live_view)
add_subdirectory(scene)
