/* ----------------------------------------------------------------------
   lj/break/gpu: lj/break with its forces and breaks on the device (the
   LAMMPS GPU package, host-built neighbor lists).  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#include "pair_lj_break_gpu.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix_lj_break_bonds.h"
#include "force.h"
#include "gpu_extra.h"
#include "lal_lj_break_ext.h"
#include "lj_break_kernel.h"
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
  apply_breaks(nevent, event_ij, event_energy, eflag, vflag);
  if (eflag_global) tally_network();
}

/* ----------------------------------------------------------------------
   take the device's breaks into the partner lists, both ends in this step.
   Each row decides its own end of a bond, and the two rows of a bond to a
   ghost see different roundings of the image (x_j + L on one, x_i - L on
   the other; 1e-4 apart in single precision at |x| ~ 1e3), so one end could
   break while the other still pulled.  Here a break of either end breaks
   both: the other end learns it from this rank's events (both atoms owned)
   or from the BREAK record that this rank queues for the partner's owner,
   as the CPU style does with newton on, delivered by sync() in this step.
   The end that had not broken loses its pull of this step on the host, in
   double precision, and its bond byte on the device.  (Running the step's
   kernel again instead would cost a force pass per such step; this costs
   one pair per one-sided bond.)  With several ranks, sync() is called every
   step: one allreduce when nothing broke, the least that tells a rank what
   the other end decided in the same step.
------------------------------------------------------------------------- */

void PairLJBreakGPU::apply_breaks(int n, const int *event_ij, const double *event_energy,
                                  int eflag, int vflag)
{
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;

  // this rank's own ends first: both rows of a bond between owned atoms report it
  std::vector<char> took(n);
  for (int k = 0; k < n; k++)
    took[k] = break_side(event_ij[2 * k], tag[event_ij[2 * k + 1]], event_energy[k]);

  std::vector<FixLJBreakBonds::Removal> removed;
  for (int k = 0; k < n; k++) {
    if (!took[k]) continue;
    const int i = event_ij[2 * k];
    const int j = event_ij[2 * k + 1];
    if (j >= nlocal)
      bonds->queue_break(tag[j], tag[i], event_energy[k]);
    else if (break_side(j, tag[i], event_energy[k]))
      removed.push_back({j, tag[i], event_energy[k]});
  }
  const std::size_t nmine = removed.size();
  // a restart may be written after this step's forces (restart steps are
  // reneighboring steps): leave no break of this step in flight
  if (comm->nprocs > 1 || bonds->pending_breaks() > 0 || neighbor->ago == 0)
    bonds->sync(&removed);
  for (std::size_t k = nmine; k < removed.size(); k++)
    if (tag[removed[k].i] < removed[k].partner) bonds->count_break(2.0 * removed[k].energy);
  if (removed.empty()) return;

  std::vector<int> row(nlocal, -1);
  for (int ii = 0; ii < list->inum; ii++) row[list->ilist[ii]] = ii;
  std::vector<int> unbond;
  for (const auto &r : removed) {
    unpull(r.i, r.partner, eflag, vflag);
    unbond.push_back(row[r.i]);
    unbond.push_back(r.partner);
  }
  ljbreak_gpu_unbond(static_cast<int>(removed.size()), unbond.data());
}

/* ----------------------------------------------------------------------
   owned atom i's end of its bond to t breaks, if it still has it; the end
   with the lower ID counts the break
------------------------------------------------------------------------- */

bool PairLJBreakGPU::break_side(int i, tagint t, double energy)
{
  const int slot = bonds->find_partner(i, t);
  if (slot < 0) return false;
  bonds->remove_slot(i, slot);
  bonds->released[i] += energy;
  if (atom->tag[i] < t) bonds->count_break(2.0 * energy);
  return true;
}

/* ----------------------------------------------------------------------
   take off what the device's row i added this step for its bond to t (the
   neighbor with that ID): the force on i, half the energy and virial, as
   the kernel and store_answers() count a full list
------------------------------------------------------------------------- */

void PairLJBreakGPU::unpull(int i, tagint t, int eflag, int vflag)
{
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  const int *type = atom->type;
  const tagint *tag = atom->tag;
  const int *jlist = list->firstneigh[i];
  for (int jj = 0; jj < list->numneigh[i]; jj++) {
    int j = jlist[jj];
    const double factor_lj = force->special_lj[sbmask(j)];
    j &= NEIGHMASK;
    if (tag[j] != t) continue;

    const int itype = type[i], jtype = type[j];
    const double delx = x[i][0] - x[j][0];
    const double dely = x[i][1] - x[j][1];
    const double delz = x[i][2] - x[j][2];
    const double r2inv = 1.0 / (delx * delx + dely * dely + delz * delz);
    const double r6inv = LJBreakKernel::r6inv(r2inv);
    double fpair =
        LJBreakKernel::fpair(factor_lj, r2inv, r6inv, lj1[itype][jtype], lj2[itype][jtype]);
    if (any_damping) {
      const double vr = delx * (v[i][0] - v[j][0]) + dely * (v[i][1] - v[j][1]) +
          delz * (v[i][2] - v[j][2]);
      fpair -= LJBreakKernel::damping(gamma[itype][jtype], vr, r2inv);
    }
    f[i][0] -= delx * fpair;
    f[i][1] -= dely * fpair;
    f[i][2] -= delz * fpair;
    if (eflag) {
      const double half = 0.5 *
          LJBreakKernel::energy(factor_lj, r6inv, lj3[itype][jtype], lj4[itype][jtype],
                                offset[itype][jtype]);
      eng_vdwl -= half;
      if (eflag_atom) eatom[i] -= half;
    }
    if (vflag) {
      const double w[6] = {0.5 * delx * delx * fpair, 0.5 * dely * dely * fpair,
                           0.5 * delz * delz * fpair, 0.5 * delx * dely * fpair,
                           0.5 * delx * delz * fpair, 0.5 * dely * delz * fpair};
      for (int k = 0; k < 6; k++) virial[k] -= w[k];
      if (vflag_atom)
        for (int k = 0; k < 6; k++) vatom[i][k] -= w[k];
    }
    return;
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
   restart files then continue on either style (read with -sf gpu they come
   back here).  LAMMPS leaves no other way: write_restart writes
   force->pair_style as it is, with no hook for a style to name itself, so
   a restart of lj/break/gpu (like one of LAMMPS's own lj/cut/gpu) could be
   read only where the GPU package and package gpu are, and a soil-layer
   run could not move between a GPU and the CPU at a restart.  Set where
   LAMMPS has just stored the name (after pair_style, after read_restart).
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
