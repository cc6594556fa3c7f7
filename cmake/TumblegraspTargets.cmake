# tumblegrasp_add_component(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates library tumblegrasp_<name> with alias tumblegrasp::<name>, public headers in
# <name>/include, and registers it for install(EXPORT).
function(tumblegrasp_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           $<$<BOOL:${TUMBLEGRASP_WARNINGS_AS_ERRORS}>:-Werror>)
endfunction()

function(tumblegrasp_add_component name)
  cmake_parse_arguments(ARG "INTERFACE" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target tumblegrasp_${name})
  if(ARG_INTERFACE)
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_compile_features(${target} INTERFACE cxx_std_20)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_DEPS})
  else()
    add_library(${target} ${ARG_SOURCES})
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_compile_features(${target} PUBLIC cxx_std_20)
    set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    tumblegrasp_set_warnings(${target})
  endif()
  if(ARG_INTERFACE)
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  endif()
  add_library(tumblegrasp::${name} ALIAS ${target})
  # One export set per component, so find_package(tumblegrasp COMPONENTS synthesizer) pulls in
  # only that component's dependencies (a controller must not need Ipopt or SQLite to link it).
  install(TARGETS ${target} EXPORT tumblegrasp_${name}Targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT tumblegrasp_${name}Targets NAMESPACE tumblegrasp::
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tumblegrasp)
endfunction()
