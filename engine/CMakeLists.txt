# The gearbox engine: geometry, contact, multibody dynamics. No YAML, no SQLite here.
file(GLOB CYCLO_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cyclo_engine STATIC ${CYCLO_ENGINE_SOURCES})
target_include_directories(cyclo_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cyclo_engine PUBLIC Eigen3::Eigen fmt::fmt)
