/* ----------------------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.

   The model follows the particle method for loose media (after Krivtsov):
   Pi(r) = D [(a/r)^12 - 2 (a/r)^6], f(r) = -Pi'(r); b = a (13/7)^(1/6)
   is the inflection point of Pi, where the attraction is largest.
------------------------------------------------------------------------- */

#include "pair_lj_break.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_lj_break_bonds.h"
#include "force.h"
#include "lj_break_kernel.h"
#include "ljbreak_version.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

using namespace LAMMPS_NS;

// b/a where Pi''(b) = 0
static const double B_OVER_A = std::pow(13.0 / 7.0, 1.0 / 6.0);
static constexpr int DEFAULT_MAXBOND = 16;
static constexpr int NEXTRA = 4;
// restart settings end with this tag and form; files written before the form keyword end
// them with mix_flag, and the int after it (a setflag, 0 or 1) is not theirs
static constexpr int RESTART_FORM_TAG = -2;

/* ---------------------------------------------------------------------- */

PairLJBreak::PairLJBreak(LAMMPS *lmp) :
    Pair(lmp), cut_global(0.0), maxbond(DEFAULT_MAXBOND), form(1.0), any_damping(false),
    D(nullptr), a(nullptr), b(nullptr), gamma(nullptr), lj1(nullptr), lj2(nullptr), lj3(nullptr),
    lj4(nullptr), asq(nullptr), bsq(nullptr), offset(nullptr), bonds(nullptr), full_list(false)
{
  restartinfo = 1;
  writedata = 1;
  single_enable = 1;

  // global outputs summed over ranks by compute pair:
  // intact bonds, broken bonds, energy released by breaking, bonds formed
  nextra = NEXTRA;
  pvector = new double[NEXTRA];
  for (int k = 0; k < NEXTRA; k++) pvector[k] = 0.0;
}

/* ---------------------------------------------------------------------- */

PairLJBreak::~PairLJBreak()
{
  if (copymode) return;
  if (modify->find_fix(FixLJBreakBonds::ID) >= 0) modify->delete_fix(FixLJBreakBonds::ID);
  delete[] pvector;

  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    memory->destroy(D);
    memory->destroy(a);
    memory->destroy(b);
    memory->destroy(gamma);
    memory->destroy(lj1);
    memory->destroy(lj2);
    memory->destroy(lj3);
    memory->destroy(lj4);
    memory->destroy(asq);
    memory->destroy(bsq);
    memory->destroy(offset);
  }
}

/* ----------------------------------------------------------------------
   bonded pairs: full Pi up to b, break beyond; others: contact for r < a
------------------------------------------------------------------------- */

void PairLJBreak::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (!bonds->formed) {
    form_network();
    flag_bonds();
  } else if (neighbor->ago == 0 || firstbonded.size() != (size_t) list->inum + 1) {
    bonds->sync();
    flag_bonds();
  }

  if (evflag) {
    if (eflag_either) {
      if (force->newton_pair) dispatch<1, 1, 1>();
      else dispatch<1, 1, 0>();
    } else {
      if (force->newton_pair) dispatch<1, 0, 1>();
      else dispatch<1, 0, 0>();
    }
  } else {
    if (force->newton_pair) dispatch<0, 0, 1>();
    else dispatch<0, 0, 0>();
  }

  // a restart may be written after this step's forces (restart steps are
  // reneighboring steps): leave no break of this step in flight
  if (neighbor->ago == 0) bonds->sync();
  if (eflag_global) tally_network();
  if (vflag_fdotr) virial_fdotr_compute();
}

/* ----------------------------------------------------------------------
   the force loop, specialised at compile time like LAMMPS's OPT styles
------------------------------------------------------------------------- */

template <int EVFLAG, int EFLAG, int NEWTON_PAIR>
void PairLJBreak::dispatch()
{
  // in 2D all z are equal and z has no images: z differences vanish
  const bool two_d = domain->dimension == 2;
  if (any_damping) {
    if (two_d) eval<EVFLAG, EFLAG, NEWTON_PAIR, 1, 1>();
    else eval<EVFLAG, EFLAG, NEWTON_PAIR, 1, 0>();
  } else {
    if (two_d) eval<EVFLAG, EFLAG, NEWTON_PAIR, 0, 1>();
    else eval<EVFLAG, EFLAG, NEWTON_PAIR, 0, 0>();
  }
}

/* ---------------------------------------------------------------------- */

template <int EVFLAG, int EFLAG, int NEWTON_PAIR, int DAMP, int TWO_D>
void PairLJBreak::eval()
{
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  const int *type = atom->type;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const double *special_lj = force->special_lj;
  double *released = bonds->released;

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const double xtmp = x[i][0];
    const double ytmp = x[i][1];
    const double ztmp = x[i][2];
    const int itype = type[i];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];
    const double *bsqi = bsq[itype];
    const double *asqi = asq[itype];
    const double *lj1i = lj1[itype];
    const double *lj2i = lj2[itype];
    const double *gammai = gamma[itype];
    unsigned char *ibonded = &bonded[firstbonded[ii]];
    // accumulate on i in registers: f[j] stores would force reloads of f[i]
    double fxtmp = 0.0, fytmp = 0.0, fztmp = 0.0;

    for (int jj = 0; jj < jnum; jj++) {
      int j = jlist[jj];
      const double factor_lj = special_lj[sbmask(j)];
      j &= NEIGHMASK;

      const double delx = xtmp - x[j][0];
      const double dely = ytmp - x[j][1];
      const double delz = TWO_D ? 0.0 : ztmp - x[j][2];
      const double rsq = delx * delx + dely * dely + delz * delz;
      const int jtype = type[j];

      const bool is_bond = ibonded[jj];
      if (rsq > bsqi[jtype]) {
        if (!is_bond) continue;
        // the bond breaks in this step; it carried Pi(r) - offset
        const double r6inv = LJBreakKernel::r6inv(1.0 / rsq);
        const double half = -0.5 *
            LJBreakKernel::energy(factor_lj, r6inv, lj3[itype][jtype], lj4[itype][jtype],
                                  offset[itype][jtype]);
        ibonded[jj] = 0;
        const int islot = bonds->find_partner(i, tag[j]);
        if (islot >= 0) bonds->remove_slot(i, islot);
        released[i] += half;
        if (j < nlocal) {
          const int jslot = bonds->find_partner(j, tag[i]);
          if (jslot >= 0) bonds->remove_slot(j, jslot);
          released[j] += half;
          bonds->count_break(2.0 * half);
        } else if (NEWTON_PAIR) {
          bonds->queue_break(tag[j], tag[i], half);
          bonds->count_break(2.0 * half);
        } else if (tag[i] < tag[j]) {
          // with newton off the owner of j computes this pair too and breaks
          // its side; one of the two ranks counts the break
          bonds->count_break(2.0 * half);
        }
        continue;
      }
      if (!is_bond && rsq >= asqi[jtype]) continue;

      const double r2inv = 1.0 / rsq;
      const double r6inv = LJBreakKernel::r6inv(r2inv);
      double fpair = LJBreakKernel::fpair(factor_lj, r2inv, r6inv, lj1i[jtype], lj2i[jtype]);
      if (DAMP) {
        const double vr = delx * (v[i][0] - v[j][0]) + dely * (v[i][1] - v[j][1]) +
            (TWO_D ? 0.0 : delz * (v[i][2] - v[j][2]));
        fpair -= LJBreakKernel::damping(gammai[jtype], vr, r2inv);
      }

      fxtmp += delx * fpair;
      fytmp += dely * fpair;
      if (!TWO_D) fztmp += delz * fpair;
      if (NEWTON_PAIR || j < nlocal) {
        f[j][0] -= delx * fpair;
        f[j][1] -= dely * fpair;
        if (!TWO_D) f[j][2] -= delz * fpair;
      }

      double evdwl = 0.0;
      if (EFLAG) {
        // contacts are shifted by Pi(a) = -D so that they are continuous at a
        const double shift = is_bond ? offset[itype][jtype] : -D[itype][jtype];
        evdwl =
            LJBreakKernel::energy(factor_lj, r6inv, lj3[itype][jtype], lj4[itype][jtype], shift);
      }
      if (EVFLAG) ev_tally(i, j, nlocal, NEWTON_PAIR, evdwl, 0.0, fpair, delx, dely, delz);
    }
    f[i][0] += fxtmp;
    f[i][1] += fytmp;
    if (!TWO_D) f[i][2] += fztmp;
  }

}


/* ----------------------------------------------------------------------
   mark the bonded entries of the neighbor list, once per rebuild, so that
   the force loop reads one byte per pair instead of searching bond lists
------------------------------------------------------------------------- */

void PairLJBreak::flag_bonds()
{
  const tagint *tag = atom->tag;
  const int inum = list->inum;
  firstbonded.resize(inum + 1);
  firstbonded[0] = 0;
  for (int ii = 0; ii < inum; ii++)
    firstbonded[ii + 1] = firstbonded[ii] + list->numneigh[list->ilist[ii]];
  bonded.resize(firstbonded[inum]);

  for (int ii = 0; ii < inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    unsigned char *ibonded = &bonded[firstbonded[ii]];
    for (int jj = 0; jj < list->numneigh[i]; jj++)
      ibonded[jj] = bonds->find_partner(i, tag[jlist[jj] & NEIGHMASK]) >= 0;
  }
}

/* ----------------------------------------------------------------------
   per-rank shares of the global network outputs; compute pair sums them.
   Bonds whose break is queued for the partner's owner are not intact.
------------------------------------------------------------------------- */

void PairLJBreak::tally_network()
{
  double intact2 = -bonds->pending_breaks();
  for (int i = 0; i < atom->nlocal; i++) intact2 += bonds->npartner[i];
  pvector[0] = 0.5 * intact2;
  pvector[1] = bonds->broken_share();
  pvector[2] = bonds->released_share();
  pvector[3] = pvector[0] + pvector[1];
}

/* ----------------------------------------------------------------------
   bond every pair closer than form * b; collective
------------------------------------------------------------------------- */

void PairLJBreak::form_network()
{
  bonds->clear_network();

  // form = 1 compares with bsq itself: the default network is the one without the keyword
  const double formsq = form * form;
  double **x = atom->x;
  const int *type = atom->type;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;

  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double delx = x[i][0] - x[j][0];
      const double dely = x[i][1] - x[j][1];
      const double delz = x[i][2] - x[j][2];
      if (delx * delx + dely * dely + delz * delz >= formsq * bsq[type[i]][type[j]]) continue;
      bonds->add_partner(i, tag[j]);
      if (full_list) continue;    // j's own row bonds j's side
      if (j < nlocal)
        bonds->add_partner(j, tag[i]);
      else
        bonds->queue_add(tag[j], tag[i]);
    }
  }
  bonds->sync();
  bonds->formed = true;
}

/* ----------------------------------------------------------------------
   drop bonds whose partner is not in the atom's neighborhood (within the
   neighbor cutoff): its atom was deleted, or moved far away between runs.
   They leave the network without counting as broken.  A partner that is
   near but beyond b breaks as usual in the setup's force computation.
   Each owner checks its own side.
------------------------------------------------------------------------- */

void PairLJBreak::prune_network()
{
  double **x = atom->x;
  const int *type = atom->type;
  const tagint *tag = atom->tag;
  const int nall = atom->nlocal + atom->nghost;

  // partner lists hold the IDs atoms had when they were recorded; after a
  // renumbering, find partners by their old IDs and store the new ones
  const bool renumbered = bonds->renumbered();
  if (renumbered) bonds->share_selftags();
  const tagint *recorded = renumbered ? bonds->selftag : tag;

  std::unordered_multimap<tagint, int> where;
  where.reserve(nall);
  for (int k = 0; k < nall; k++) where.emplace(recorded[k], k);

  bigint nforget = 0;
  for (int i = 0; i < atom->nlocal; i++) {
    for (int slot = bonds->npartner[i] - 1; slot >= 0; slot--) {
      int near = -1;
      auto range = where.equal_range(bonds->partner[i][slot]);
      for (auto it = range.first; it != range.second && near < 0; ++it) {
        const int k = it->second;
        const double delx = x[i][0] - x[k][0];
        const double dely = x[i][1] - x[k][1];
        const double delz = x[i][2] - x[k][2];
        if (delx * delx + dely * dely + delz * delz <= neighbor->cutneighsq[type[i]][type[k]])
          near = k;
      }
      if (near < 0) {
        bonds->forget_bond(i, slot);
        nforget++;
      } else {
        bonds->partner[i][slot] = tag[near];
      }
    }
  }
  if (renumbered) bonds->adopt_tags();

  bigint nall_forget = 0;
  MPI_Allreduce(&nforget, &nall_forget, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (nall_forget && comm->me == 0)
    error->warning(FLERR,
                   "Pair style lj/break: {} bond ends whose partner was deleted or moved beyond "
                   "the neighbor cutoff were removed from the network (not counted as broken)",
                   nall_forget);
}

/* ----------------------------------------------------------------------
   tag-based bonds need each bond to have one image within b, and no other
   image of a partner in the neighbor list
------------------------------------------------------------------------- */

void PairLJBreak::check_box()
{
  double bmax = 0.0;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) bmax = std::max(bmax, std::sqrt(bsq[i][j]));
  // flag_bonds() flags every list entry that carries a partner's ID; a periodic image
  // of a partner lies at least L - b away and must therefore be beyond the list's reach
  const double reach = bmax + neighbor->cutneighmax;
  const double *prd = domain->prd;
  const char *names = "xyz";
  for (int d = 0; d < domain->dimension; d++) {
    if (!domain->periodicity[d]) continue;
    if (prd[d] < 2.0 * bmax)
      error->all(FLERR,
                 "Pair style lj/break: periodic box length {} in {} is shorter than 2 b = {}",
                 prd[d], names[d], 2.0 * bmax);
    if (prd[d] < reach)
      error->all(FLERR,
                 "Pair style lj/break: periodic box length {} in {} is shorter than b + neighbor "
                 "cutoff = {}: a bond partner's periodic image would be in the neighbor list; "
                 "use a longer box or a smaller skin",
                 prd[d], names[d], reach);
  }
}

/* ----------------------------------------------------------------------
   form the network at the first setup after pair_style; later setups only
   drop bonds to atoms that are gone
------------------------------------------------------------------------- */

void PairLJBreak::setup()
{
  check_box();
  if (!bonds->formed) {
    form_network();
  } else {
    bonds->sync();
    prune_network();
  }
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::allocate()
{
  allocated = 1;
  const int np1 = atom->ntypes + 1;

  memory->create(setflag, np1, np1, "pair:setflag");
  for (int i = 1; i < np1; i++)
    for (int j = i; j < np1; j++) setflag[i][j] = 0;

  memory->create(cutsq, np1, np1, "pair:cutsq");
  memory->create(D, np1, np1, "pair:D");
  memory->create(a, np1, np1, "pair:a");
  memory->create(b, np1, np1, "pair:b");
  memory->create(gamma, np1, np1, "pair:gamma");
  memory->create(lj1, np1, np1, "pair:lj1");
  memory->create(lj2, np1, np1, "pair:lj2");
  memory->create(lj3, np1, np1, "pair:lj3");
  memory->create(lj4, np1, np1, "pair:lj4");
  memory->create(asq, np1, np1, "pair:asq");
  memory->create(bsq, np1, np1, "pair:bsq");
  memory->create(offset, np1, np1, "pair:offset");
}

/* ----------------------------------------------------------------------
   pair_style lj/break [cutoff Rc] [maxbond N] [form F]
   issuing pair_style lj/break again starts a fresh bond network
------------------------------------------------------------------------- */

void PairLJBreak::settings(int narg, char **arg)
{
  cut_global = 0.0;
  maxbond = DEFAULT_MAXBOND;
  form = 1.0;

  for (int iarg = 0; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (key != "cutoff" && key != "maxbond" && key != "form")
      error->all(FLERR,
                 "Pair style lj/break: unknown keyword {} (expected cutoff, maxbond or form)", key);
    if (iarg + 1 >= narg) error->all(FLERR, "Pair style lj/break: keyword {} needs a value", key);
    const char *value = arg[iarg + 1];
    if (key == "cutoff") {
      if (!utils::is_double(value) || (cut_global = utils::numeric(FLERR, value, false, lmp)) <= 0.0)
        error->all(FLERR, "Pair style lj/break: cutoff {} must be a number > 0", value);
    } else if (key == "maxbond") {
      if (!utils::is_integer(value) || (maxbond = utils::inumeric(FLERR, value, false, lmp)) < 1)
        error->all(FLERR, "Pair style lj/break: maxbond {} must be an integer >= 1", value);
    } else {
      if (!utils::is_double(value) || (form = utils::numeric(FLERR, value, false, lmp)) <= 0.0 ||
          form > 1.0)
        error->all(FLERR, "Pair style lj/break: form {} must be a number in (0, 1]", value);
    }
  }

  if (modify->find_fix(FixLJBreakBonds::ID) >= 0) modify->delete_fix(FixLJBreakBonds::ID);
  bonds = nullptr;
  // which build made these results: the log says it, on every LAMMPS
  if (comm->me == 0)
    utils::logmesg(lmp, std::string("lj/break v") + LJBREAK_VERSION + " (git " +
                            LJBREAK_GIT_REVISION + "), built for LAMMPS " +
                            LJBREAK_LAMMPS_VERSION_STRING + "\n");
}

/* ----------------------------------------------------------------------
   pair_coeff I J D a [b] [gamma G]
------------------------------------------------------------------------- */

void PairLJBreak::coeff(int narg, char **arg)
{
  if (narg < 4 || narg > 7)
    error->all(FLERR,
               "Pair style lj/break: pair_coeff expects I J D a [b] [gamma G], got {} arguments",
               narg);
  if (!allocated) allocate();

  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  // parse numbers here so that a bad one is reported with its name
  auto number = [&](const char *name, const char *text) {
    if (!utils::is_double(text))
      error->all(FLERR, "Pair style lj/break: pair_coeff {} = '{}' is not a number", name, text);
    return utils::numeric(FLERR, text, false, lmp);
  };
  const double D_one = number("D", arg[2]);
  const double a_one = number("a", arg[3]);
  if (D_one <= 0.0) error->all(FLERR, "Pair style lj/break: pair_coeff D = {} must be > 0", arg[2]);
  if (a_one <= 0.0) error->all(FLERR, "Pair style lj/break: pair_coeff a = {} must be > 0", arg[3]);

  double b_one = B_OVER_A * a_one;
  double gamma_one = 0.0;
  int iarg = 4;
  if (iarg < narg && utils::is_double(arg[iarg])) {
    b_one = number("b", arg[iarg]);
    if (b_one <= a_one)
      error->all(FLERR, "Pair style lj/break: pair_coeff b = {} must be > a = {}", arg[iarg],
                 arg[3]);
    iarg++;
  }
  if (iarg < narg) {
    if (strcmp(arg[iarg], "gamma") != 0)
      error->all(FLERR, "Pair style lj/break: unknown pair_coeff keyword {} (expected gamma)",
                 arg[iarg]);
    if (iarg + 1 >= narg)
      error->all(FLERR, "Pair style lj/break: pair_coeff keyword gamma needs a value");
    gamma_one = number("gamma", arg[iarg + 1]);
    if (gamma_one < 0.0)
      error->all(FLERR, "Pair style lj/break: pair_coeff gamma = {} must be >= 0", arg[iarg + 1]);
    iarg += 2;
  }
  if (iarg != narg)
    error->all(FLERR, "Pair style lj/break: pair_coeff has an unexpected argument {} after gamma",
               arg[iarg]);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      D[i][j] = D_one;
      a[i][j] = a_one;
      b[i][j] = b_one;
      gamma[i][j] = gamma_one;
      setflag[i][j] = 1;
      count++;
    }
  }
  if (count == 0)
    error->all(FLERR, "Pair style lj/break: pair_coeff {} {} names no type pair", arg[0], arg[1]);
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::init_style()
{
  if (!atom->tag_enable)
    error->all(FLERR, "Pair style lj/break requires atom IDs (atom_modify id yes)");

  check_damping();
  request_neighbors();

  const int ifix = modify->find_fix(FixLJBreakBonds::ID);
  if (ifix >= 0)
    bonds = dynamic_cast<FixLJBreakBonds *>(modify->fix[ifix]);
  else
    bonds = dynamic_cast<FixLJBreakBonds *>(
        modify->add_fix(fmt::format("{} all {} {}", FixLJBreakBonds::ID,
                                    FixLJBreakBonds::STYLE, maxbond)));
  if (!bonds)
    error->all(FLERR, "Pair style lj/break: fix {} is not of style {}", FixLJBreakBonds::ID,
               FixLJBreakBonds::STYLE);
}

/* ----------------------------------------------------------------------
   a half list: each pair once
------------------------------------------------------------------------- */

void PairLJBreak::request_neighbors()
{
#if LJBREAK_LAMMPS_VERSION_NUMBER >= 20220217
  neighbor->add_request(this);
#else
  neighbor->request(this, instance_me);
#endif
}

/* ----------------------------------------------------------------------
   fix adapt may switch damping on or off
------------------------------------------------------------------------- */

void PairLJBreak::reinit()
{
  Pair::reinit();
  check_damping();
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::check_damping()
{
  any_damping = false;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      const double g = setflag[i][j] ? gamma[i][j] : mixed_gamma(i, j);
      if (g > 0.0) any_damping = true;
    }
  if (any_damping && !comm->ghost_velocity)
    error->all(FLERR, "Pair style lj/break: gamma > 0 needs ghost velocities (comm_modify vel yes)");
}

/* ----------------------------------------------------------------------
   gamma of an unset type pair: the geometric mean, like an energy
------------------------------------------------------------------------- */

double PairLJBreak::mixed_gamma(int i, int j) const
{
  return std::sqrt(gamma[i][i] * gamma[j][j]);
}

/* ----------------------------------------------------------------------
   mixing: D and gamma like energies, a and b like distances (pair_modify mix)
------------------------------------------------------------------------- */

double PairLJBreak::init_one(int i, int j)
{
  if (setflag[i][j] == 0) {
    D[i][j] = mix_energy(D[i][i], D[j][j], a[i][i], a[j][j]);
    a[i][j] = mix_distance(a[i][i], a[j][j]);
    b[i][j] = mix_distance(b[i][i], b[j][j]);
    gamma[i][j] = mixed_gamma(i, j);
  }
  if (cut_global > 0.0 && cut_global < b[i][j])
    error->all(FLERR, "Pair style lj/break: cutoff {} is shorter than b = {} of types {} {}",
               cut_global, b[i][j], i, j);

  const double a6 = std::pow(a[i][j], 6.0);
  lj1[i][j] = 12.0 * D[i][j] * a6 * a6;
  lj2[i][j] = 12.0 * D[i][j] * a6;
  lj3[i][j] = D[i][j] * a6 * a6;
  lj4[i][j] = 2.0 * D[i][j] * a6;
  asq[i][j] = a[i][j] * a[i][j];
  bsq[i][j] = b[i][j] * b[i][j];
  if (offset_flag) {
    const double ratio6 = a6 / std::pow(b[i][j], 6.0);
    offset[i][j] = D[i][j] * ratio6 * (ratio6 - 2.0);
  } else {
    offset[i][j] = 0.0;
  }

  D[j][i] = D[i][j];
  a[j][i] = a[i][j];
  b[j][i] = b[i][j];
  gamma[j][i] = gamma[i][j];
  lj1[j][i] = lj1[i][j];
  lj2[j][i] = lj2[i][j];
  lj3[j][i] = lj3[i][j];
  lj4[j][i] = lj4[i][j];
  asq[j][i] = asq[i][j];
  bsq[j][i] = bsq[i][j];
  offset[j][i] = offset[i][j];

  return (cut_global > 0.0) ? cut_global : b[i][j];
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      fwrite(&setflag[i][j], sizeof(int), 1, fp);
      if (setflag[i][j]) {
        fwrite(&D[i][j], sizeof(double), 1, fp);
        fwrite(&a[i][j], sizeof(double), 1, fp);
        fwrite(&b[i][j], sizeof(double), 1, fp);
        fwrite(&gamma[i][j], sizeof(double), 1, fp);
      }
    }
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();

  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
      if (setflag[i][j]) {
        if (me == 0) {
          utils::sfread(FLERR, &D[i][j], sizeof(double), 1, fp, nullptr, error);
          utils::sfread(FLERR, &a[i][j], sizeof(double), 1, fp, nullptr, error);
          utils::sfread(FLERR, &b[i][j], sizeof(double), 1, fp, nullptr, error);
          utils::sfread(FLERR, &gamma[i][j], sizeof(double), 1, fp, nullptr, error);
        }
        MPI_Bcast(&D[i][j], 1, MPI_DOUBLE, 0, world);
        MPI_Bcast(&a[i][j], 1, MPI_DOUBLE, 0, world);
        MPI_Bcast(&b[i][j], 1, MPI_DOUBLE, 0, world);
        MPI_Bcast(&gamma[i][j], 1, MPI_DOUBLE, 0, world);
      }
    }
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::write_restart_settings(FILE *fp)
{
  fwrite(&cut_global, sizeof(double), 1, fp);
  fwrite(&maxbond, sizeof(int), 1, fp);
  fwrite(&offset_flag, sizeof(int), 1, fp);
  fwrite(&mix_flag, sizeof(int), 1, fp);
  fwrite(&RESTART_FORM_TAG, sizeof(int), 1, fp);
  fwrite(&form, sizeof(double), 1, fp);
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::read_restart_settings(FILE *fp)
{
  if (comm->me == 0) {
    utils::sfread(FLERR, &cut_global, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &maxbond, sizeof(int), 1, fp, nullptr, error);
    utils::sfread(FLERR, &offset_flag, sizeof(int), 1, fp, nullptr, error);
    utils::sfread(FLERR, &mix_flag, sizeof(int), 1, fp, nullptr, error);
    // A file from before the form keyword (it bonded every pair within b) has no tag, and
    // nothing in it marks where its settings end: the int after them belongs to the next
    // reader, read_restart()'s first setflag or, for a sub-style, pair hybrid's own flags,
    // which this style cannot hand it to. Reading it is the only way to tell the two
    // formats apart, and stepping back the only way to give it back.
    int tag;
    utils::sfread(FLERR, &tag, sizeof(int), 1, fp, nullptr, error);
    if (tag == RESTART_FORM_TAG) {
      utils::sfread(FLERR, &form, sizeof(double), 1, fp, nullptr, error);
    } else {
      form = 1.0;
      if (fseek(fp, -(long) sizeof(int), SEEK_CUR) != 0)
        error->one(FLERR, "Pair style lj/break: cannot step back in the restart file");
    }
  }
  MPI_Bcast(&cut_global, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&maxbond, 1, MPI_INT, 0, world);
  MPI_Bcast(&offset_flag, 1, MPI_INT, 0, world);
  MPI_Bcast(&mix_flag, 1, MPI_INT, 0, world);
  MPI_Bcast(&form, 1, MPI_DOUBLE, 0, world);
}

/* ----------------------------------------------------------------------
   coefficients only: a data file does not keep the bond network
------------------------------------------------------------------------- */

void PairLJBreak::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    fprintf(fp, "%d %.17g %.17g %.17g gamma %.17g\n", i, D[i][i], a[i][i], b[i][i], gamma[i][i]);
}

/* ---------------------------------------------------------------------- */

void PairLJBreak::write_data_all(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++)
      fprintf(fp, "%d %d %.17g %.17g %.17g gamma %.17g\n", i, j, D[i][j], a[i][j], b[i][j], gamma[i][j]);
}

/* ----------------------------------------------------------------------
   the conservative part of compute() for one pair (damping needs velocities)
------------------------------------------------------------------------- */

double PairLJBreak::single(int i, int j, int itype, int jtype, double rsq, double /*factor_coul*/,
                           double factor_lj, double &fforce)
{
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  bool bonded = false;
  if (bonds && i < nlocal)
    bonded = bonds->find_partner(i, tag[j]) >= 0;
  else if (bonds && j < nlocal)
    bonded = bonds->find_partner(j, tag[i]) >= 0;

  fforce = 0.0;
  if (bonded ? rsq > bsq[itype][jtype] : rsq >= asq[itype][jtype]) return 0.0;

  const double r2inv = 1.0 / rsq;
  const double r6inv = LJBreakKernel::r6inv(r2inv);
  fforce = LJBreakKernel::fpair(factor_lj, r2inv, r6inv, lj1[itype][jtype], lj2[itype][jtype]);
  const double shift = bonded ? offset[itype][jtype] : -D[itype][jtype];
  return LJBreakKernel::energy(factor_lj, r6inv, lj3[itype][jtype], lj4[itype][jtype], shift);
}

/* ---------------------------------------------------------------------- */

void *PairLJBreak::extract(const char *str, int &dim)
{
  dim = 2;
  if (strcmp(str, "D") == 0) return (void *) D;
  if (strcmp(str, "a") == 0) return (void *) a;
  if (strcmp(str, "b") == 0) return (void *) b;
  if (strcmp(str, "gamma") == 0) return (void *) gamma;
  return nullptr;
}

/* ---------------------------------------------------------------------- */

double PairLJBreak::memory_usage()
{
  const int n = atom->ntypes + 1;
  return Pair::memory_usage() + 13.0 * n * n * sizeof(double) + bonded.capacity() +
      firstbonded.capacity() * sizeof(bigint);
}
