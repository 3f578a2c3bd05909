# docs/architecture.md's library table against the link graph CMake really builds: every
# lodge_library (and the three executables) writes its direct LINK_LIBRARIES to a file at
# generate time, and link_graph_test.py compares them with the table's "depends on" column.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
get_property(_lodge_libs GLOBAL PROPERTY LODGE_LIBRARIES)
set(_graph "")
foreach(_lib IN LISTS _lodge_libs)
  get_target_property(_dir lodge_${_lib} SOURCE_DIR)
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR} ${_dir})
  string(APPEND _graph
    "lodge::${_lib}\t${_rel}\t$<JOIN:$<TARGET_PROPERTY:lodge_${_lib},LINK_LIBRARIES>,|>\n")
endforeach()
foreach(_exe lodge lodge-coordinator lodge-worker)
  get_target_property(_dir ${_exe} SOURCE_DIR)
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR} ${_dir})
  string(APPEND _graph "${_exe}\t${_rel}\t$<JOIN:$<TARGET_PROPERTY:${_exe},LINK_LIBRARIES>,|>\n")
endforeach()
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/link_graph.tsv CONTENT "${_graph}")

add_test(NAME architecture.doc_matches_link_graph
  COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/link_graph_test.py
    --graph ${CMAKE_CURRENT_BINARY_DIR}/link_graph.tsv
    --doc ${PROJECT_SOURCE_DIR}/docs/architecture.md)
set_tests_properties(architecture.doc_matches_link_graph PROPERTIES LABELS unit TIMEOUT 30)
