# The results database (SQLite): schema, writer, views, export, merge.
file(GLOB CYCLO_DB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cyclo_db STATIC ${CYCLO_DB_SOURCES})
target_include_directories(cyclo_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cyclo_db PUBLIC cyclo_engine SQLite::SQLite3 spdlog::spdlog)
