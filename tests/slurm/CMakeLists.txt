# Shell tests of the cluster scripts (scripts/slurm/, scripts/nightly.sh) through the binary.
# slurm_submit_resubmit starts a real single-node Slurm (munged, slurmctld, slurmd) in a temporary
# directory; exit 77 = skipped because Slurm or munge is not installed or the test is not root (a
# daemon that cannot start as root fails the test). At its timeout ctest sends SIGTERM (CMake >=
# 3.27; older ones ignore the property and the script's own watchdog sends it at 1400 s), which the
# script traps to stop its daemons by PID and remove its files.
add_test(NAME slurm_submit_resubmit
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm.sh $<TARGET_FILE:tumblegrasp> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm_submit_resubmit PROPERTIES LABELS "slurm;slow" TIMEOUT 1500 SKIP_RETURN_CODE 77
                     TIMEOUT_SIGNAL_NAME SIGTERM TIMEOUT_SIGNAL_GRACE_PERIOD 30)

add_test(NAME nightly_regeneration
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_nightly.sh $<TARGET_FILE:tumblegrasp> ${PROJECT_SOURCE_DIR})
set_tests_properties(nightly_regeneration PROPERTIES LABELS "scripts;slow" TIMEOUT 1500)
