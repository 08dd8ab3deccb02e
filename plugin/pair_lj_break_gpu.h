/* -*- c++ -*- ----------------------------------------------------------
   lj/break/gpu: lj/break with its forces and breaks on the device (the
   LAMMPS GPU package, host-built neighbor lists).  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LMP_PAIR_LJ_BREAK_GPU_H
#define LMP_PAIR_LJ_BREAK_GPU_H

#include "pair_lj_break.h"

namespace LAMMPS_NS {

// The bond network stays the CPU style's (the fix's partner lists, so that
// migration, restarts and the computes behave alike); the device holds a
// copy as one byte per full-list slot and reports each step only the bonds
// that broke, which are then removed from the partner lists here, from both
// ends in the same step.

class PairLJBreakGPU : public PairLJBreak {
 public:
  PairLJBreakGPU(class LAMMPS *);
  ~PairLJBreakGPU() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void read_restart(FILE *) override;
  void init_style() override;
  void reinit() override;
  void setup() override;
  double memory_usage() override;

 protected:
  void request_neighbors() override;

 private:
  int gpu_mode;
  double cpu_time;
  bool refresh;    // the host's network changed outside compute(): upload it

  void apply_breaks(int n, const int *event_ij, const double *event_energy, int eflag,
                    int vflag);
  bool break_side(int i, tagint t, double energy);
  void unpull(int i, tagint t, int eflag, int vflag);
  void answer_to_cpu_name();
};

}    // namespace LAMMPS_NS

#endif
