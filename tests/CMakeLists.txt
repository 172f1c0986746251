# One GoogleTest executable per test folder (tests/<area>/*.cpp), sharing tests/support, so an area's
# tests build and run without the other areas.
include(GoogleTest)
file(GLOB support_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(funco_test_support STATIC ${support_srcs})
target_link_libraries(funco_test_support PUBLIC funco_core GTest::gtest GTest::gmock)
target_include_directories(funco_test_support PUBLIC ${CMAKE_SOURCE_DIR})

file(GLOB areas LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area ${areas})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area} AND NOT area STREQUAL "support")
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
    if(srcs)
      add_executable(test_${area} ${srcs})
      # tests/<area> links the library of that area (funco_<area>) when there is one, else everything.
      if(TARGET funco_${area})
        set(area_lib funco_${area})
      else()
        set(area_lib funco_stages)
      endif()
      target_link_libraries(test_${area} PRIVATE funco_test_support ${area_lib} GTest::gtest_main)
      gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60
                           PROPERTIES ENVIRONMENT "FUNCO_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
    endif()
  endif()
endforeach()
