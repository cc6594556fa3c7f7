# find_package(tumblegrasp) from the install tree: install, build a consumer against it, run it.
add_test(NAME packaging_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(packaging_find_package PROPERTIES LABELS "packaging;slow" TIMEOUT 600 RUN_SERIAL TRUE)
