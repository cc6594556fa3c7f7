# Shell tests of the cluster scripts (scripts/slurm/, scripts/nightly.sh) through the binary.
# slurm_submit_resubmit starts a real single-node Slurm (munged, slurmctld, slurmd) in a temporary
# directory; exit 77 = skipped because the daemons cannot start (the reason is printed).
add_test(NAME slurm_submit_resubmit
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:tumblegrasp> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm_submit_resubmit PROPERTIES LABELS "slurm;slow" TIMEOUT 1500 SKIP_RETURN_CODE 77)

add_test(NAME nightly_regeneration
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/nightly_test.sh $<TARGET_FILE:tumblegrasp> ${PROJECT_SOURCE_DIR})
set_tests_properties(nightly_regeneration PROPERTIES LABELS "scripts;slow" TIMEOUT 1500)
