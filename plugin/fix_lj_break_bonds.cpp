/* ----------------------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#include "fix_lj_break_bonds.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "ljbreak_version.h"
#include "memory.h"

#include <cstring>
#include <unordered_map>

using namespace LAMMPS_NS;
using namespace FixConst;

static constexpr int RECORD_SIZE = 4;

/* ----------------------------------------------------------------------
   arguments: ID group LJ_BREAK_BONDS maxbond
------------------------------------------------------------------------- */

FixLJBreakBonds::FixLJBreakBonds(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), formed(false), maxbond(0), npartner(nullptr), nbond0(nullptr),
    released(nullptr), partner(nullptr), selftag(nullptr), npending_breaks(0),
    nbroken_local(0.0), released_local(0.0), nbroken_total(0.0), released_total(0.0),
    overflow_tag(0)
{
  if (narg != 4) error->all(FLERR, "Illegal fix {} command: expected 4 arguments, got {}", style, narg);
  maxbond = utils::inumeric(FLERR, arg[3], false, lmp);
  if (maxbond < 1) error->all(FLERR, "Illegal fix {} command: maxbond = {} must be >= 1", style, maxbond);

  restart_global = 1;
  restart_peratom = 1;
  create_attribute = 1;
  comm_forward = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

/* ---------------------------------------------------------------------- */

FixLJBreakBonds::~FixLJBreakBonds()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(npartner);
  memory->destroy(nbond0);
  memory->destroy(released);
  memory->destroy(partner);
  memory->destroy(selftag);
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::setmask()
{
  return 0;
}

/* ----------------------------------------------------------------------
   every command that writes or runs calls init(): no record is left behind
------------------------------------------------------------------------- */

void FixLJBreakBonds::init()
{
  sync();
}

/* ----------------------------------------------------------------------
   between runs atoms may be deleted or renumbered: leave no record behind
------------------------------------------------------------------------- */

void FixLJBreakBonds::post_run()
{
  sync();
}

/* ----------------------------------------------------------------------
   start again with no bonds; the pair style forms the network at its next setup
------------------------------------------------------------------------- */

void FixLJBreakBonds::clear_network()
{
  formed = false;
  records.clear();
  npending_breaks = 0;
  nbroken_local = released_local = nbroken_total = released_total = 0.0;
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::add_partner(int i, tagint t)
{
  // no room: remembered, and stopped at the next sync() on every rank together (an error
  // of one rank alone aborts MPI and may lose its message)
  if (npartner[i] == maxbond) {
    if (!overflow_tag) overflow_tag = atom->tag[i];
    return;
  }
  partner[i][npartner[i]++] = t;
  nbond0[i]++;
}

/* ----------------------------------------------------------------------
   collective: stop every rank with the ID of an atom that had no room
------------------------------------------------------------------------- */

void FixLJBreakBonds::report_overflow()
{
  tagint worst = 0;
  MPI_Allreduce(&overflow_tag, &worst, 1, MPI_LMP_TAGINT, MPI_MAX, world);
  overflow_tag = 0;    // a library caller may go on after the error
  error->all(FLERR,
             "Pair style lj/break: atom {} has more than {} bonds; "
             "raise the capacity with the pair_style lj/break keyword maxbond",
             worst, maxbond);
}

/* ----------------------------------------------------------------------
   a bond breaks: it stays counted in nbond0, which makes the damage
------------------------------------------------------------------------- */

void FixLJBreakBonds::remove_slot(int i, int slot)
{
  partner[i][slot] = partner[i][--npartner[i]];
}

/* ----------------------------------------------------------------------
   a bond leaves the network without breaking (its partner was deleted)
------------------------------------------------------------------------- */

void FixLJBreakBonds::forget_bond(int i, int slot)
{
  remove_slot(i, slot);
  nbond0[i]--;
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::queue_add(tagint target, tagint t)
{
  records.push_back({target, t, 0.0, ADD});
}

/* ----------------------------------------------------------------------
   the bond target-t broke on this rank; the rank owning target learns it
   at the next sync().  Until then it still counts the bond as intact, so
   the totals subtract the pending records.
------------------------------------------------------------------------- */

void FixLJBreakBonds::queue_break(tagint target, tagint t, double energy)
{
  records.push_back({target, t, energy, BREAK});
  npending_breaks++;
}

/* ----------------------------------------------------------------------
   each break is counted once, by one rank
------------------------------------------------------------------------- */

void FixLJBreakBonds::count_break(double energy)
{
  nbroken_local += 1.0;
  released_local += energy;
}

/* ---------------------------------------------------------------------- */

double FixLJBreakBonds::broken_share() const
{
  return nbroken_local + (comm->me == 0 ? nbroken_total : 0.0);
}

/* ---------------------------------------------------------------------- */

double FixLJBreakBonds::released_share() const
{
  return released_local + (comm->me == 0 ? released_total : 0.0);
}

/* ----------------------------------------------------------------------
   true if a BREAK record removed a bond that atom i still had
------------------------------------------------------------------------- */

bool FixLJBreakBonds::apply(const Record &rec, int i)
{
  const int slot = find_partner(i, rec.partner);
  if (rec.op == ADD) {
    if (slot < 0) add_partner(i, rec.partner);
    return false;
  }
  if (slot < 0) return false;
  remove_slot(i, slot);
  released[i] += rec.energy;
  return true;
}

/* ----------------------------------------------------------------------
   collective: every rank receives all queued records and applies those
   whose target it owns.  Records are rare (one per bond that breaks across
   a subdomain boundary), so one allreduce per call is the usual cost.
   removed, if given, receives the bond sides that BREAK records removed.
------------------------------------------------------------------------- */

void FixLJBreakBonds::sync(std::vector<Removal> *removed)
{
  const int nmine = static_cast<int>(records.size());
  double mine[4] = {static_cast<double>(nmine), nbroken_local, released_local,
                    overflow_tag ? 1.0 : 0.0};
  double all[4];
  MPI_Allreduce(mine, all, 4, MPI_DOUBLE, MPI_SUM, world);
  if (all[3] > 0.0) report_overflow();
  nbroken_total += all[1];
  released_total += all[2];
  nbroken_local = released_local = 0.0;
  const int ntotal = static_cast<int>(all[0]);
  if (ntotal == 0) return;

  std::vector<double> sendbuf(RECORD_SIZE * nmine);
  for (int k = 0; k < nmine; k++) {
    double *rec = &sendbuf[RECORD_SIZE * k];
    rec[0] = ubuf(records[k].target).d;
    rec[1] = ubuf(records[k].partner).d;
    rec[2] = records[k].energy;
    rec[3] = records[k].op;
  }
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  int nsend = RECORD_SIZE * nmine;
  MPI_Allgather(&nsend, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  std::vector<double> recvbuf(RECORD_SIZE * ntotal);
  MPI_Allgatherv(sendbuf.data(), nsend, MPI_DOUBLE, recvbuf.data(), counts.data(), displs.data(),
                 MPI_DOUBLE, world);

  std::unordered_multimap<tagint, Record> by_target;
  by_target.reserve(ntotal);
  for (int k = 0; k < ntotal; k++) {
    const double *rec = &recvbuf[RECORD_SIZE * k];
    Record r{(tagint) ubuf(rec[0]).i, (tagint) ubuf(rec[1]).i, rec[2], static_cast<int>(rec[3])};
    by_target.emplace(r.target, r);
  }
  const tagint *tag = atom->tag;
  for (int i = 0; i < atom->nlocal; i++) {
    auto range = by_target.equal_range(tag[i]);
    for (auto it = range.first; it != range.second; ++it)
      if (apply(it->second, i) && removed)
        removed->push_back({i, it->second.partner, it->second.energy});
  }

  records.clear();
  npending_breaks = 0;
  int over = overflow_tag ? 1 : 0, any_over = 0;    // from the records just applied
  MPI_Allreduce(&over, &any_over, 1, MPI_INT, MPI_MAX, world);
  if (any_over) report_overflow();
}

/* ----------------------------------------------------------------------
   collective: did a command (delete_atoms compress yes, reset_atom_ids)
   give atoms new IDs since their partners were recorded?
------------------------------------------------------------------------- */

bool FixLJBreakBonds::renumbered()
{
  int mine = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if (selftag[i] != atom->tag[i]) mine = 1;
  int any = 0;
  MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, world);
  return any;
}

/* ----------------------------------------------------------------------
   ghosts get the old IDs of their atoms, to translate partner lists
------------------------------------------------------------------------- */

void FixLJBreakBonds::share_selftags()
{
#if LJBREAK_LAMMPS_VERSION_NUMBER >= 20220217
  comm->forward_comm(this);
#else
  comm->forward_comm_fix(this);
#endif
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::adopt_tags()
{
  for (int i = 0; i < atom->nlocal; i++) selftag[i] = atom->tag[i];
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/,
                                       int * /*pbc*/)
{
  for (int k = 0; k < n; k++) buf[k] = ubuf(selftag[list[k]]).d;
  return n;
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::unpack_forward_comm(int n, int first, double *buf)
{
  for (int k = 0; k < n; k++) selftag[first + k] = (tagint) ubuf(buf[k]).i;
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::write_restart(FILE *fp)
{
  // the totals are complete: init() or the reneighboring step has synced;
  // every rank is called, only rank 0 has the file
  if (comm->me != 0) return;
  double list[4] = {formed ? 1.0 : 0.0, static_cast<double>(maxbond), nbroken_total,
                    released_total};
  int size = sizeof(list);
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(list, sizeof(double), 4, fp);
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::restart(char *buf)
{
  double list[4];
  memcpy(list, buf, sizeof(list));
  formed = list[0] > 0.5;
  nbroken_total = list[2];
  released_total = list[3];
  const int stored = static_cast<int>(list[1]);
  if (stored != maxbond)
    error->all(FLERR, "Pair style lj/break: restart file has maxbond {}, this run has {}", stored,
               maxbond);
}

/* ---------------------------------------------------------------------- */

double FixLJBreakBonds::memory_usage()
{
  return (double) atom->nmax * (2 * sizeof(int) + sizeof(double) + (maxbond + 1) * sizeof(tagint));
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::grow_arrays(int nmax)
{
  memory->grow(npartner, nmax, "lj/break:npartner");
  memory->grow(nbond0, nmax, "lj/break:nbond0");
  memory->grow(released, nmax, "lj/break:released");
  memory->grow(partner, nmax, maxbond, "lj/break:partner");
  memory->grow(selftag, nmax, "lj/break:selftag");
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::copy_arrays(int i, int j, int /*delflag*/)
{
  npartner[j] = npartner[i];
  nbond0[j] = nbond0[i];
  released[j] = released[i];
  selftag[j] = selftag[i];
  memcpy(partner[j], partner[i], npartner[i] * sizeof(tagint));
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::set_arrays(int i)
{
  npartner[i] = 0;
  nbond0[i] = 0;
  released[i] = 0.0;
  selftag[i] = atom->tag[i];
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::pack_exchange(int i, double *buf)
{
  int m = 0;
  buf[m++] = npartner[i];
  buf[m++] = nbond0[i];
  buf[m++] = released[i];
  buf[m++] = ubuf(selftag[i]).d;
  for (int k = 0; k < npartner[i]; k++) buf[m++] = ubuf(partner[i][k]).d;
  return m;
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::unpack_exchange(int nlocal, double *buf)
{
  int m = 0;
  npartner[nlocal] = static_cast<int>(buf[m++]);
  nbond0[nlocal] = static_cast<int>(buf[m++]);
  released[nlocal] = buf[m++];
  selftag[nlocal] = (tagint) ubuf(buf[m++]).i;
  for (int k = 0; k < npartner[nlocal]; k++) partner[nlocal][k] = (tagint) ubuf(buf[m++]).i;
  return m;
}

/* ----------------------------------------------------------------------
   buf[0] holds the length of this atom's record, as LAMMPS expects
------------------------------------------------------------------------- */

int FixLJBreakBonds::pack_restart(int i, double *buf)
{
  int m = 1 + pack_exchange(i, &buf[1]);
  buf[0] = m;
  return m;
}

/* ---------------------------------------------------------------------- */

void FixLJBreakBonds::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  unpack_exchange(nlocal, &extra[nlocal][m + 1]);
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::size_restart(int i)
{
  return 5 + npartner[i];
}

/* ---------------------------------------------------------------------- */

int FixLJBreakBonds::maxsize_restart()
{
  return 5 + maxbond;
}
