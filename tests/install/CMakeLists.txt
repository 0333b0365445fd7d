# The install tree works for another project (label install): cmake --install
# into a scratch prefix, then a consumer built with find_package(calib) and
# with pkg-config runs one onboard update.
# The man pages are checked when they are built (help2man found, cmake/man_pages.cmake).
if(TARGET calib_man_pages)
  set(CALIB_MAN_CHECK man)
else()
  set(CALIB_MAN_CHECK no-man)
endif()
add_test(NAME install.consumer_builds_against_install_tree
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/scratch ${CALIB_MAN_CHECK})
set_tests_properties(install.consumer_builds_against_install_tree PROPERTIES LABELS install TIMEOUT 300)
