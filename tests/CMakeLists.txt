find_package(GTest REQUIRED)
include(GoogleTest)

# Each area of the tree has its own test folder; folders appear as the
# corresponding code lands.
foreach(dir core task sim ground dds e2e bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
