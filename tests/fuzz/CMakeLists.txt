# libFuzzer harnesses (scripts/fuzz builds them with clang++-14 -fsanitize=fuzzer,address,undefined in its own
# build folder; not part of the normal build or scripts/test). Each harness is the executable fuzz_<name> linked
# with the modules it reads through; its seed corpus is corpus/<name>/. fuzz_parsers: the harnesses that need no
# solver (quick to build); fuzz_all: every harness.
function(rigcal_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_all fuzz_${name})
endfunction()
add_custom_target(fuzz_all)
add_custom_target(fuzz_parsers)
foreach(h dataset result sim_config stations_config import_vnl import_bouguet import_euroc import_ethz import_visp)
  add_dependencies(fuzz_parsers fuzz_${h})
endforeach()
rigcal_add_fuzzer(dataset rigcal::io)
rigcal_add_fuzzer(result rigcal::io rigcal::export)
rigcal_add_fuzzer(sim_config rigcal::sim)
rigcal_add_fuzzer(stations_config rigcal::sim)
rigcal_add_fuzzer(import_vnl rigcal::import)
rigcal_add_fuzzer(import_bouguet rigcal::import)
rigcal_add_fuzzer(import_euroc rigcal::import)
rigcal_add_fuzzer(import_ethz rigcal::import)
rigcal_add_fuzzer(import_visp rigcal::import opencv_imgcodecs)  # it writes the image its folder needs
rigcal_add_fuzzer(joint_config rigcal::solver)
rigcal_add_fuzzer(static_config rigcal::solver)
rigcal_add_fuzzer(pose_only_config rigcal::solver)
rigcal_add_fuzzer(stepwise_config rigcal::stepwise)
