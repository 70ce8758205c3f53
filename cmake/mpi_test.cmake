# MPI test helpers. Open MPI refuses to start as root without the two
# OMPI_ALLOW_RUN_AS_ROOT variables, and FindMPI caps MPIEXEC_MAX_NUMPROCS at
# the core count (2 here), so runs above that need --oversubscribe.
set(CINESCHED_MPI_ENV
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  OMPI_MCA_rmaps_base_oversubscribe=1
  # Waiting ranks spin; yielding keeps oversubscribed test runs from starving.
  OMPI_MCA_mpi_yield_when_idle=1
  # Ranks run a worker and a communication thread; binding a rank to one
  # core would make them share it.
  OMPI_MCA_hwloc_base_binding_policy=none)
set(CINESCHED_MPIEXEC ${MPIEXEC_EXECUTABLE} --oversubscribe ${MPIEXEC_PREFLAGS})

# add_mpi_test(name NP n TARGET exe [ARGS ...] [MPIEXEC_FLAGS ...]): runs
# `exe ARGS` on n ranks, with MPIEXEC_FLAGS (e.g. a binding) before the exe.
# MPI tests share one resource lock: two oversubscribed jobs on 2 cores
# would time each other out.
function(add_mpi_test name)
  cmake_parse_arguments(ARG "" "NP;TARGET;TIMEOUT" "ARGS;MPIEXEC_FLAGS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name}_np${ARG_NP}
    COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${ARG_NP} ${ARG_MPIEXEC_FLAGS}
            $<TARGET_FILE:${ARG_TARGET}> ${MPIEXEC_POSTFLAGS} ${ARG_ARGS})
  set_tests_properties(${name}_np${ARG_NP} PROPERTIES
    ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi TIMEOUT ${ARG_TIMEOUT}
    LABELS mpi)
endfunction()
