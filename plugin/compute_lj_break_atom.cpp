/* ----------------------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#include "compute_lj_break_atom.h"

#include "atom.h"
#include "error.h"
#include "fix_lj_break_bonds.h"
#include "memory.h"
#include "modify.h"
#include "pair_lj_break.h"
#include "update.h"

using namespace LAMMPS_NS;

static constexpr int NCOLUMNS = 4;

/* ---------------------------------------------------------------------- */

ComputeLJBreakAtom::ComputeLJBreakAtom(LAMMPS *lmp, int narg, char **arg) :
    Compute(lmp, narg, arg), nmax(0), values(nullptr), bonds(nullptr)
{
  if (narg != 3)
    error->all(FLERR, "Illegal compute {} command: no arguments after the style, got {}", style,
               narg - 3);
  peratom_flag = 1;
  size_peratom_cols = NCOLUMNS;
}

/* ---------------------------------------------------------------------- */

ComputeLJBreakAtom::~ComputeLJBreakAtom()
{
  memory->destroy(values);
}

/* ---------------------------------------------------------------------- */

void ComputeLJBreakAtom::init()
{
  const int ifix = modify->find_fix(FixLJBreakBonds::ID);
  bonds = (ifix >= 0) ? dynamic_cast<FixLJBreakBonds *>(modify->fix[ifix]) : nullptr;
  if (!bonds) error->all(FLERR, "Compute {} needs pair style lj/break", style);
}

/* ----------------------------------------------------------------------
   sync first, so that breaks decided on other ranks are counted
------------------------------------------------------------------------- */

void ComputeLJBreakAtom::compute_peratom()
{
  invoked_peratom = update->ntimestep;
  bonds->sync();

  if (atom->nmax > nmax) {
    memory->destroy(values);
    nmax = atom->nmax;
    memory->create(values, nmax, NCOLUMNS, "lj/break/atom:values");
    array_atom = values;
  }

  const int *mask = atom->mask;
  for (int i = 0; i < atom->nlocal; i++) {
    double *row = values[i];
    if (mask[i] & groupbit) {
      const int intact = bonds->npartner[i];
      const int broken = bonds->nbond0[i] - intact;
      row[0] = intact;
      row[1] = broken;
      row[2] = (bonds->nbond0[i] > 0) ? static_cast<double>(broken) / bonds->nbond0[i] : 0.0;
      row[3] = bonds->released[i];
    } else {
      row[0] = row[1] = row[2] = row[3] = 0.0;
    }
  }
}

/* ---------------------------------------------------------------------- */

double ComputeLJBreakAtom::memory_usage()
{
  return (double) nmax * NCOLUMNS * sizeof(double);
}
