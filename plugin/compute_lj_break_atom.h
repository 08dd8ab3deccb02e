/* -*- c++ -*- ----------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LMP_COMPUTE_LJ_BREAK_ATOM_H
#define LMP_COMPUTE_LJ_BREAK_ATOM_H

#include "compute.h"

namespace LAMMPS_NS {

// compute ID group lj/break/atom: per-atom intact bonds, broken bonds,
// damage (broken / bonds at network formation), released energy

class ComputeLJBreakAtom : public Compute {
 public:
  ComputeLJBreakAtom(class LAMMPS *, int, char **);
  ~ComputeLJBreakAtom() override;
  void init() override;
  void compute_peratom() override;
  double memory_usage() override;

 private:
  int nmax;
  double **values;
  class FixLJBreakBonds *bonds;
};

}    // namespace LAMMPS_NS

#endif
