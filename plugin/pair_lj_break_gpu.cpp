/* ----------------------------------------------------------------------
   lj/break/gpu: lj/break with its forces and breaks on the device (the
   LAMMPS GPU package, host-built neighbour lists).  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#include "pair_lj_break_gpu.h"

#include "atom.h"
#include "error.h"
#include "fix_lj_break_bonds.h"
#include "force.h"
#include "gpu_extra.h"
#include "lal_lj_break_ext.h"
#include "neigh_list.h"
#include "neigh_request.h"
#include "neighbor.h"
#include "suffix.h"

#include <algorithm>
#include <type_traits>

using namespace LAMMPS_NS;

// the device reads tags and partner lists as int
static_assert(std::is_same<tagint, int>::value, "lj/break/gpu needs LAMMPS_SMALLBIG (int tags)");

// FixGPU's modes (fix_gpu.cpp): only host-built lists (package gpu neigh no)
static constexpr int GPU_FORCE = 0;

/* ---------------------------------------------------------------------- */

PairLJBreakGPU::PairLJBreakGPU(LAMMPS *lmp) :
    PairLJBreak(lmp), gpu_mode(GPU_FORCE), cpu_time(0.0), refresh(true)
{
  respa_enable = 0;
  full_list = true;
  suffix_flag |= Suffix::GPU;
  GPU_EXTRA::gpu_ready(lmp->modify, lmp->error);
}

/* ---------------------------------------------------------------------- */

PairLJBreakGPU::~PairLJBreakGPU()
{
  ljbreak_gpu_clear();
}

/* ----------------------------------------------------------------------
   launch the device's step, then take its breaks into the partner lists;
   the forces come back in FixGPU::post_force
------------------------------------------------------------------------- */

void PairLJBreakGPU::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (!bonds->formed) {
    form_network();
    refresh = true;
  } else if (neighbor->ago == 0) {
    bonds->sync();
  }

  const LJBreakBondInput in{refresh || neighbor->ago == 0, atom->nlocal, atom->tag,
                            bonds->npartner, bonds->partner[0], bonds->maxbond,
                            any_damping ? atom->v : nullptr};
  int host_start;
  bool success = true;
  const int *event_ij;
  const double *event_energy;
  const int nevent = ljbreak_gpu_compute(
      neighbor->ago, list->inum, atom->nlocal + atom->nghost, atom->x, atom->type, list->ilist,
      list->numneigh, list->firstneigh, eflag, vflag, eflag_atom, vflag_atom, host_start,
      cpu_time, success, in, &event_ij, &event_energy);
  if (!success) error->one(FLERR, "Pair style lj/break/gpu: insufficient memory on accelerator");
  refresh = false;
  apply_breaks(nevent, event_ij, event_energy);

  if (neighbor->ago == 0) bonds->sync();
  if (eflag_global) tally_network();
}

/* ----------------------------------------------------------------------
   each owned atom's side of a bond that broke on the device; the atom with
   the lower ID counts the break (its partner's row reports the other side)
------------------------------------------------------------------------- */

void PairLJBreakGPU::apply_breaks(int n, const int *event_ij, const double *event_energy)
{
  const tagint *tag = atom->tag;
  for (int k = 0; k < n; k++) {
    const int i = event_ij[2 * k];
    const int j = event_ij[2 * k + 1];
    const int slot = bonds->find_partner(i, tag[j]);
    if (slot >= 0) bonds->remove_slot(i, slot);
    bonds->released[i] += event_energy[k];
    if (tag[i] < tag[j]) bonds->count_break(2.0 * event_energy[k]);
  }
}

/* ----------------------------------------------------------------------
   the CPU style's checks and network, then the device's tables
------------------------------------------------------------------------- */

void PairLJBreakGPU::init_style()
{
  if (force->newton_pair)
    error->all(FLERR, "Pair style lj/break/gpu requires newton pair off (package gpu sets it)");
  PairLJBreak::init_style();

  // init_one() mixes the coefficients (Pair::init calls it again later);
  // the device takes them all now
  double maxcut = 0.0;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      const double cut = init_one(i, j);
      maxcut = std::max(maxcut, cut);
      cutsq[i][j] = cutsq[j][i] = cut * cut;
    }
  const double cell_size = maxcut + neighbor->skin;
  const int maxspecial = atom->molecular != Atom::ATOMIC ? atom->maxspecial : 0;
  const int max_nbors = static_cast<int>(5e-2 * neighbor->oneatom);
  const int success = ljbreak_gpu_init(atom->ntypes + 1, lj1, lj2, lj3, lj4, offset, bsq, asq, D,
                                       gamma, force->special_lj, atom->nlocal,
                                       atom->nlocal + atom->nghost, max_nbors, maxspecial,
                                       cell_size, gpu_mode, screen);
  int worst;
  MPI_Allreduce(&success, &worst, 1, MPI_INT, MPI_MIN, world);
  if (worst == LJBREAK_GPU_UNSAFE_LANES)
    error->all(FLERR,
               "Pair style lj/break/gpu: package gpu tpa > 1 on a CPU OpenCL device without "
               "sub-groups (PoCL) gives wrong forces (the lanes of an atom are summed without "
               "synchronisation); use tpa 1");
  GPU_EXTRA::check_flag(success, error, world);
  if (gpu_mode != GPU_FORCE)
    error->all(FLERR,
               "Pair style lj/break/gpu needs host-built neighbor lists: use package gpu ... "
               "neigh no (-pk gpu N neigh no); device-built lists are not supported");
  refresh = true;
}

/* ----------------------------------------------------------------------
   the style answers to the CPU style's name lj/break (force->pair_style):
   restart and data files then continue on either style (read with -sf gpu
   they come back here), and compute pair / fix adapt pair lj/break find it
   with or without -sf gpu.  Set where LAMMPS has just stored the name.
------------------------------------------------------------------------- */

void PairLJBreakGPU::answer_to_cpu_name()
{
  if (force->pair != this) return;    // a hybrid sub-style keeps its name
  delete[] force->pair_style;
  force->pair_style = utils::strdup("lj/break");
}

/* ---------------------------------------------------------------------- */

void PairLJBreakGPU::settings(int narg, char **arg)
{
  PairLJBreak::settings(narg, arg);
  answer_to_cpu_name();
}

/* ---------------------------------------------------------------------- */

void PairLJBreakGPU::read_restart(FILE *fp)
{
  PairLJBreak::read_restart(fp);
  answer_to_cpu_name();
}

/* ----------------------------------------------------------------------
   one full list: each atom decides its own side of its bonds
------------------------------------------------------------------------- */

void PairLJBreakGPU::request_neighbors()
{
  const int irequest = neighbor->request(this, instance_me);
  neighbor->requests[irequest]->half = 0;
  neighbor->requests[irequest]->full = 1;
}

/* ----------------------------------------------------------------------
   fix adapt changed coefficients
------------------------------------------------------------------------- */

void PairLJBreakGPU::reinit()
{
  PairLJBreak::reinit();
  ljbreak_gpu_reinit(atom->ntypes + 1, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gamma);
}

/* ----------------------------------------------------------------------
   the network may have changed between runs (pruned, re-formed)
------------------------------------------------------------------------- */

void PairLJBreakGPU::setup()
{
  PairLJBreak::setup();
  refresh = true;
}

/* ---------------------------------------------------------------------- */

double PairLJBreakGPU::memory_usage()
{
  return PairLJBreak::memory_usage() + ljbreak_gpu_bytes();
}
