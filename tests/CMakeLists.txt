# One GoogleTest executable per test folder (tests/<area>/*.cpp), sharing tests/support, so an area's
# tests build and run without the other areas.
include(GoogleTest)
file(GLOB support_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(funco_test_support STATIC ${support_srcs})
# gradcheck.cpp (the one finite-difference harness for every op and model) needs the engine.
target_link_libraries(funco_test_support PUBLIC funco_nn funco_core GTest::gtest GTest::gmock)
target_include_directories(funco_test_support PUBLIC ${CMAKE_SOURCE_DIR})

file(GLOB areas LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area ${areas})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area} AND NOT area MATCHES "^(support|fuzz)$")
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
      # The area as a label: `make test-asan` runs a subset of areas (ctest -L).
      gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60
                           PROPERTIES ENVIRONMENT "FUNCO_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp" LABELS ${area})
    endif()
  endif()
endforeach()
# The readers' fuzz targets and their replays (label fuzz).
add_subdirectory(fuzz)

# CLI contract: exit codes, --json results and error messages of the `funco` executable.
set(cli ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh)
set(cli_cache ${CMAKE_BINARY_DIR}/test_tmp/cli_cache)
function(funco_cli_test name code pattern)
  add_test(NAME cli.${name} COMMAND bash ${cli} ${code} ${pattern} $<TARGET_FILE:funco> --cache ${cli_cache} ${ARGN})
endfunction()
funco_cli_test(help 0 "Subcommands" --help)
funco_cli_test(hands_json 0 "\"valid_parts\":20" hands --hand parametric --json)
funco_cli_test(annotate_parametric 0 "is valid" annotate --hand parametric --check)
funco_cli_test(unknown_hand 2 "hand 'nohand': no annotation" annotate --hand nohand --check)
funco_cli_test(missing_annotation_file 2 "/nonexistent/x.yaml: file not found" annotate --hand /nonexistent/x.yaml --check)
funco_cli_test(bad_option 2 "not expected" hands --no-such-option)
funco_cli_test(unknown_bench 2 "unknown area" bench nosuch)
funco_cli_test(objects_bad_name 2 "not of the form dataset\\+name" objects --object nonsense)
funco_cli_test(cloud_missing_input 2 "/nonexistent/k.json: file not found" cloud --depth /nonexistent/missing.png --intrinsics /nonexistent/k.json --out /tmp/x.xyz)
# A constructed grasp written as a grasp file, then simulated from the file: the D(R,O) protocol end to end.
add_test(NAME cli.eval_grasp_file COMMAND bash -c
  "set -e; d=${CMAKE_BINARY_DIR}/test_tmp/cli_eval; mkdir -p $d; f=$<TARGET_FILE:funco>;\
   $f --cache ${cli_cache} eval --demo --shape sphere --save $d/g.csv >/dev/null;\
   $f --cache ${cli_cache} --json eval --grasps $d/g.csv --out $d/r.csv --force | grep -q '\"success\":1.0,\"success_protocol_only\":1.0}';\
   grep -q '^parametric,shape+sphere,approach-seed,1,' $d/r.csv;\
   $f --cache ${cli_cache} eval --grasps $d/g.csv --out $d/r.json | grep -q '(cached)';\
   grep -q '\"links_in_contact\"' $d/r.json;\
   $f --cache ${cli_cache} --json eval --grasps $d/g.csv --engines simbody,mujoco | grep -q '\"agreement\":{\"mujoco\":{\"grasps\":1,\"held\":1.0,';\
   $f --cache ${cli_cache} --json eval --grasps $d/g.csv --perturb-wrist 0.3 | grep -q '\"success\":0.0,\"success_protocol_only\":0.0}';\
   $f --cache ${cli_cache} --json grasps --filter $d/g.csv --out $d/kept.fgs | grep -q '\"survivors\":1';\
   $f --cache ${cli_cache} --json grasps --filter $d/g.csv --robust-wrist 0.3 --out $d/none.csv | grep -q '\"survivors\":0';\
   $f --cache ${cli_cache} --json grasps --filter $d/kept.fgs --hands allegro --out $d/none.csv | grep -q '\"grasps\":0';\
   $f --cache ${cli_cache} report --results $d/r.json --out $d/report >/dev/null;\
   grep -q '| approach-seed | 100.0 | 100.0 |' $d/report/report.md; test -s $d/report/report.html")
funco_cli_test(eval_needs_input 2 "give --grasps FILE or --demo" eval)
funco_cli_test(eval_unknown_engine 2 "nosuch not in" eval --grasps x.csv --engine nosuch)
funco_cli_test(eval_demo_engine 2 "need --grasps" eval --demo --engine mujoco)
funco_cli_test(robust_needs_filter 2 "--robust-wrist needs --filter" grasps --build --robust-wrist 0.002)
funco_cli_test(generate_needs_hand 2 "give --hand" generate --n 2)
funco_cli_test(generate_bad_finger_scale 2 "finger-scale" generate --hand parametric --object shape+box --finger-scale 5)
funco_cli_test(eval_bad_finger_scale 2 "a finger-scaled hand is" hands --hand parametric@fingers9)
# The finger-length study: grasps of a scaled hand carry its name and are simulated on the scaled hand.
add_test(NAME cli.finger_scale COMMAND bash -c
  "set -e; d=${CMAKE_BINARY_DIR}/test_tmp/cli_fingers; mkdir -p $d; f=$<TARGET_FILE:funco>;\
   $f --cache ${cli_cache} --jobs 1 generate --hand parametric --object shape+box --n 2 --finger-scale 1.2 --out $d/g.csv >/dev/null;\
   grep -q '^parametric@fingers1.20,shape+box,' $d/g.csv;\
   $f --cache ${cli_cache} --json eval --grasps $d/g.csv --out $d/r.json --force | grep -q '\"per_hand\":{\"parametric@fingers1.20\"'")
# `make paper-report` end to end at the smallest sizes, no data folder (docs/experiments.md).
add_test(NAME cli.make_paper COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/paper.sh $<TARGET_FILE:funco> ${cli_cache}
         ${CMAKE_BINARY_DIR}/test_tmp/cli_paper)
# The hand-representation ablations (docs/model.md, "Ablations"): a tiny `train --no-fpa` records fpa=off, `generate`
# follows its checkpoint (and accepts the agreeing flag), a disagreeing flag or warm start is refused (exit 2).
add_test(NAME cli.train_generate_nofpa COMMAND bash -c
  "set -e; d=${CMAKE_BINARY_DIR}/test_tmp/cli_nofpa; rm -rf $d; mkdir -p $d; f=\"$<TARGET_FILE:funco> --cache $d/cache --jobs 1\";\
   $f --json train --config tiny --grasps ${CMAKE_CURRENT_SOURCE_DIR}/cli/one_grasp.csv --out $d/run --epochs 1 --steps-per-epoch 1 --no-fpa\
     | grep -q '\"representation\":{\"cfa\":true,\"fpa\":false}';\
   for flags in '' --no-fpa; do $f --json generate --hand parametric --object shape+box --n 1 --ckpt $d/run/last.ckpt $flags\
     | grep -q '\"representation\":{\"cfa\":true,\"fpa\":false}'; done;\
   test -f $d/cache/hands/parametric.nofpa.bin; test ! -e $d/cache/hands/parametric.bin;\
   bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh 2 'run/last.ckpt: the checkpoint was trained with fpa=off, cfa=on; --no-fpa --no-cfa asks for fpa=off, cfa=off'\
     $f generate --hand parametric --object shape+box --n 1 --ckpt $d/run/last.ckpt --no-fpa --no-cfa;\
   bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.sh 2 'run/last.ckpt: .*without --no-fpa/--no-cfa the command asks for fpa=on, cfa=on'\
     $f train --config tiny --grasps ${CMAKE_CURRENT_SOURCE_DIR}/cli/one_grasp.csv --out $d/warm --init $d/run/last.ckpt")
funco_cli_test(generate_representation_mismatch 2 "funco_cpu.ckpt: the checkpoint was trained with fpa=on, cfa=on. --no-fpa asks for fpa=off, cfa=on"
               generate --hand parametric --object shape+box --n 1 --no-fpa)
# A hand annotated in a temporary folder: generate -> eval -> report with --annotations (skips without data).
add_test(NAME cli.new_hand_anywhere COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/new_hand.sh $<TARGET_FILE:funco>
         ${cli_cache} ${CMAKE_BINARY_DIR}/test_tmp/cli_new_hand)
set_tests_properties(cli.new_hand_anywhere PROPERTIES SKIP_RETURN_CODE 77)
funco_cli_test(annotations_not_a_folder 2 "--annotations /nonexistent/dir: not a folder" --annotations /nonexistent/dir hands --hand parametric)
funco_cli_test(annotate_frames 0 "CLAMPED from 0|open pose" annotate --hand parametric --frames)
funco_cli_test(annotate_needs_hand 2 "give --hand H" annotate --check)
funco_cli_test(annotate_urdf_needs_frames 2 "only with --frames" annotate --urdf /nonexistent/h.urdf --check)
# Numeric options outside any sane range are refused by name (exit 2), before work is done.
funco_cli_test(jobs_negative 2 "--jobs" --jobs -1 hands --hand parametric)
funco_cli_test(jobs_huge 2 "--jobs" --jobs 100000000 hands --hand parametric)
funco_cli_test(train_epochs_negative 2 "--epochs" train --epochs -1 --grasps x.csv)
funco_cli_test(train_lr_negative 2 "--lr" train --lr -1 --grasps x.csv)
funco_cli_test(train_batch_zero 2 "--batch" train --batch 0 --grasps x.csv)
funco_cli_test(train_batch_huge 2 "--batch" train --batch 100000 --grasps x.csv)
# A config file gets the checkpoint's bounds, field by field, before the grasps are read or anything is sized.
funco_cli_test(train_config_huge 2 "huge_config.json: model config: node_dim 1000000 is outside \\[1, 4096\\]"
               train --config ${CMAKE_CURRENT_SOURCE_DIR}/cli/huge_config.json --grasps x.csv --out x)
funco_cli_test(generate_n_huge 2 "--n" generate --hand parametric --n 2000000000 --out x.csv)
funco_cli_test(synth_n_huge 2 "--n" synth --hand parametric --object box --n 3000000000 --out x.csv)
funco_cli_test(synth_seed_negative 2 "--seed" synth --hand parametric --object box --seed -1 --out x.csv)
# Counts in the billions are refused up front naming the flag (before a checkpoint, hand or object is loaded).
funco_cli_test(generate_ddim_steps_huge 2 "--ddim-steps: Value 2000000000 not in range" generate --hand parametric --ddim-steps 2000000000 --out x.csv)
funco_cli_test(grasps_hand_target_huge 2 "--hand-target 'allegro=2000000000': N is outside \\[0, 100000\\]"
               grasps --build --cached --hand-target allegro=2000000000 --out x.fgs)
funco_cli_test(grasps_hand_target_junk 2 "--hand-target 'allegro=5x': N is not a whole number" grasps --build --cached --hand-target allegro=5x --out x.fgs)
funco_cli_test(synth_set_count_huge 2 "--set refine_iterations: 3e\\+09 is not a whole number in \\[0, 100000\\]"
               synth --hand parametric --object box --set refine_iterations=3e9 --out x.csv)
funco_cli_test(eval_perturb_huge 2 "--perturb-wrist" eval --grasps x.csv --perturb-wrist 1e100)
funco_cli_test(eval_perturb_over_1m 2 "--perturb-wrist" eval --grasps x.csv --perturb-wrist 1.5)
# The global --jobs after a sub-command (fallthrough) keeps its range; the sub-commands' own numeric options too.
funco_cli_test(eval_jobs_negative 2 "--jobs" eval --grasps x.csv --jobs -1)
funco_cli_test(grasps_jobs_huge 2 "--jobs" grasps --filter x.csv -j 100000000)
funco_cli_test(generate_seed_negative 2 "--seed" generate --hand parametric --seed -1 --out x.csv)
funco_cli_test(generate_noise_huge 2 "--noise-scale" generate --hand parametric --noise-scale 1e30 --out x.csv)
funco_cli_test(generate_best_of_zero 2 "--best-of" generate --hand parametric --object shape+box --refine --best-of 0 --out x.csv)
funco_cli_test(train_steps_negative 2 "--steps-per-epoch" train --steps-per-epoch -5 --grasps x.csv)
funco_cli_test(vqvae_epochs_huge 2 "--epochs" vqvae --epochs 1000000000)
funco_cli_test(vqvae_lr_huge 2 "--lr" vqvae --lr 1e30)
funco_cli_test(report_renders_negative 2 "--renders" report --results x.json --out x --renders -1)
funco_cli_test(synth_renders_negative 2 "--renders" synth --hand parametric --object box --renders -3 --out x.csv)
funco_cli_test(targets_per_hand_negative 2 "--per-hand" targets --grasps x.csv --per-hand -1)
funco_cli_test(pt_max_items_huge 2 "--max-items" pt x.pt --max-items 99999999999)
funco_cli_test(cloud_voxel_negative 2 "--voxel" cloud --depth d.png --intrinsics k.json --out x.xyz --voxel -1)
funco_cli_test(cloud_voxel_tiny 2 "--voxel: .* below 1e-5" cloud --depth d.png --intrinsics k.json --out x.xyz --voxel 1e-300)
funco_cli_test(cloud_depth_range 2 "--min-depth .* must be below --max-depth" cloud --depth d.png --intrinsics k.json --out x.xyz --min-depth 3 --max-depth 1)
# A grasp exported as binary glTF (the container is checked by tests/hand/test_grasp_gltf.cpp).
add_test(NAME cli.export_glb COMMAND bash -c
  "set -e; d=${CMAKE_BINARY_DIR}/test_tmp/cli_export; rm -rf $d; mkdir -p $d; f=$<TARGET_FILE:funco>;\
   $f --cache ${cli_cache} eval --demo --shape box --save $d/g.csv >/dev/null;\
   $f --cache ${cli_cache} --json export --grasps $d/g.csv --out $d/glb --states | grep -q '\"grasps\":1';\
   test \"$(head -c 4 $d/glb/0001_parametric_shape+box.glb)\" = glTF")
funco_cli_test(export_bad_rows 2 "--rows '9': '9' is outside 1..1" export --grasps ${CMAKE_CURRENT_SOURCE_DIR}/cli/one_grasp.csv --out /tmp/x --rows 9)
# MPI (docs/scaling.md): the distributed module's sum, broadcast and gather on 2 ranks; tests/stages runs `funco train` on 2
# ranks against one process (both skip without mpirun). CI runs as root, hence --allow-run-as-root.
set(mpirun_2 "mpirun --oversubscribe --allow-run-as-root -np 2")
add_test(NAME dist.mpi_2ranks COMMAND bash -c
  "command -v mpirun >/dev/null || { echo 'mpirun not found (apt-get install openmpi-bin): skipped'; exit 77; };\
   FUNCO_TEST_RANKS=2 ${mpirun_2} -x FUNCO_TEST_RANKS $<TARGET_FILE:test_dist>")
set_tests_properties(dist.mpi_2ranks PROPERTIES SKIP_RETURN_CODE 77)
# `funco eval --grasps` on 2 ranks writes the one-process result document (tests/cli/eval_mpi.sh).
add_test(NAME cli.eval_mpi_2ranks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/eval_mpi.sh $<TARGET_FILE:funco>
         ${CMAKE_BINARY_DIR}/test_tmp/cli_eval_mpi)
set_tests_properties(cli.eval_mpi_2ranks PROPERTIES SKIP_RETURN_CODE 77)
# A full disk (a filled tmpfs; needs root, skips otherwise): every stage exits 1 naming the file and the reason.
add_test(NAME cli.disk_full COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/disk_full.sh $<TARGET_FILE:funco>
         ${CMAKE_BINARY_DIR}/test_tmp/cli_disk_full)
set_tests_properties(cli.disk_full PROPERTIES SKIP_RETURN_CODE 77)
target_compile_definitions(test_stages PRIVATE FUNCO_EXE="$<TARGET_FILE:funco>")
add_dependencies(test_stages funco)
