# tests of the io module
rigcal_add_test(io_test SOURCES dataset_test.cc result_test.cc LIBS rigcal::io)
# runs the real `rigcal validate` on corrupted datasets
rigcal_add_test(io_bad_input_test SOURCES bad_input_test.cc LIBS rigcal::io)
add_dependencies(io_bad_input_test rigcal)
# bad input through the commands that write (solve, import, export, ...): exit 2, file and line named, nothing written
rigcal_add_test(io_bad_input_commands_test SOURCES bad_input_commands_test.cc LIBS rigcal::io)
add_dependencies(io_bad_input_commands_test rigcal)
