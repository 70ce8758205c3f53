# Sourced by the scripts: what Open MPI needs on this kind of machine.
# As root, Open MPI refuses to start without these two.
if [ "$(id -u)" -eq 0 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# More ranks than cores is allowed (tests run up to 8 ranks on 2 cores).
export OMPI_MCA_rmaps_base_oversubscribe=1
# Each rank runs oneTBB workers plus a communication thread: binding a rank
# to a single core (Open MPI's default for 2 ranks) would make them share it.
export OMPI_MCA_hwloc_base_binding_policy=none
# Waiting ranks spin inside MPI; yielding lets a rank's own worker thread run.
export OMPI_MCA_mpi_yield_when_idle=1
