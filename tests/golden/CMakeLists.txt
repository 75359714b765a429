# The golden check of the engine alone (engine.cpp), for builds that cannot hold the whole
# of cyclo (the aarch64 cross build), and the host program that writes its jobs (jobs.cpp).
add_executable(golden_engine engine.cpp)
target_link_libraries(golden_engine PRIVATE cyclo_engine)
if(TARGET cyclo_runner)
  add_executable(golden_jobs jobs.cpp)
  target_link_libraries(golden_jobs PRIVATE cyclo_runner)
endif()
