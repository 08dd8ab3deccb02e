/* ----------------------------------------------------------------------
   lj/break on the device: the calls the pair style makes into LAMMPS_AL.
   GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#include "lal_lj_break.h"

using namespace LAMMPS_AL;

static LJBreak<PRECISION, ACC_PRECISION> LJBMF;

/* ----------------------------------------------------------------------
   rank 0 compiles the kernels first (one JIT message), then the other
   ranks sharing each device initialise in turn, as the GPU package does
------------------------------------------------------------------------- */

int ljbreak_gpu_init(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                     double **offset, double **bsq, double **asq, double **D, double **gamma,
                     double *special_lj, int nlocal, int nall, int max_nbors, int maxspecial,
                     double cell_size, int &gpu_mode, FILE *screen)
{
  LJBMF.clear();
  gpu_mode = LJBMF.device->gpu_mode();
  const double gpu_split = LJBMF.device->particle_split();
  const int first_gpu = LJBMF.device->first_device();
  const int last_gpu = LJBMF.device->last_device();
  const int world_me = LJBMF.device->world_me();
  const int gpu_rank = LJBMF.device->gpu_rank();
  const int procs_per_gpu = LJBMF.device->procs_per_gpu();

  LJBMF.device->init_message(screen, "lj/break", first_gpu, last_gpu);
  const bool message = LJBMF.device->replica_me() == 0 && screen;
  if (message) {
    fprintf(screen, "Initializing Device and compiling on process 0...");
    fflush(screen);
  }
  auto init_here = [&]() {
    return LJBMF.init(ntypes, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gamma, special_lj, nlocal,
                      nall, max_nbors, maxspecial, cell_size, gpu_split, screen);
  };
  int init_ok = 0;
  if (world_me == 0) init_ok = init_here();
  LJBMF.device->world_barrier();
  if (message) fprintf(screen, "Done.\n");

  for (int i = 0; i < procs_per_gpu; i++) {
    if (message) {
      fprintf(screen, "Initializing Device %d on core %d...", first_gpu, i);
      fflush(screen);
    }
    if (gpu_rank == i && world_me != 0) init_ok = init_here();
    LJBMF.device->gpu_barrier();
    if (message) fprintf(screen, "Done.\n");
  }
  if (message) fprintf(screen, "\n");
  if (init_ok == 0) LJBMF.estimate_gpu_overhead();
  return init_ok;
}

/* ----------------------------------------------------------------------
   coefficients changed (fix adapt): every rank sharing a device in turn
------------------------------------------------------------------------- */

void ljbreak_gpu_reinit(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                        double **offset, double **bsq, double **asq, double **D, double **gamma)
{
  const int world_me = LJBMF.device->world_me();
  const int gpu_rank = LJBMF.device->gpu_rank();
  const int procs_per_gpu = LJBMF.device->procs_per_gpu();
  if (world_me == 0) LJBMF.reinit(ntypes, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gamma);
  LJBMF.device->world_barrier();
  for (int i = 0; i < procs_per_gpu; i++) {
    if (gpu_rank == i && world_me != 0)
      LJBMF.reinit(ntypes, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gamma);
    LJBMF.device->gpu_barrier();
  }
}

/* ---------------------------------------------------------------------- */

void ljbreak_gpu_clear()
{
  LJBMF.clear();
}

/* ---------------------------------------------------------------------- */

int ljbreak_gpu_compute(int ago, int inum, int nall, double **host_x, int *host_type,
                        int *ilist, int *numj, int **firstneigh, bool eflag, bool vflag,
                        bool eatom, bool vatom, int &host_start, double cpu_time,
                        bool &success, const LJBreakBondInput &bonds, const int **event_ij,
                        const double **event_energy)
{
  const int n = LJBMF.compute(ago, inum, nall, host_x, host_type, ilist, numj, firstneigh, eflag,
                              vflag, eatom, vatom, host_start, cpu_time, success, bonds);
  *event_ij = LJBMF.event_ij.data();
  *event_energy = LJBMF.event_energy.data();
  return n;
}

/* ---------------------------------------------------------------------- */

void ljbreak_gpu_unbond(int n, const int *row_tag)
{
  LJBMF.unbond(n, row_tag);
}

/* ---------------------------------------------------------------------- */

double ljbreak_gpu_bytes()
{
  return LJBMF.host_memory_usage();
}

/* ---------------------------------------------------------------------- */

double ljbreak_gpu_device_bytes()
{
  return LJBMF.device_bytes();
}
