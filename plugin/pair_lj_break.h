/* -*- c++ -*- ----------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LMP_PAIR_LJ_BREAK_H
#define LMP_PAIR_LJ_BREAK_H

#include "pair.h"

#include <vector>

namespace LAMMPS_NS {

// Pi(r) = D [(a/r)^12 - 2 (a/r)^6] on bonded pairs up to r = b, where a
// bond breaks for good; other pairs only repel, with Pi(r) + D for r < a.
// Optional viscous damping -gamma (v_ij.e_ij) e_ij on bonds and contacts.

class PairLJBreak : public Pair {
 public:
  PairLJBreak(class LAMMPS *);
  ~PairLJBreak() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  void reinit() override;
  void setup() override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  void write_data(FILE *) override;
  void write_data_all(FILE *) override;
  double single(int, int, int, int, double, double, double, double &) override;
  void *extract(const char *, int &) override;
  double memory_usage() override;

 protected:
  double cut_global;    // neighbor cutoff requested with the cutoff keyword, 0 = use b
  int maxbond;          // capacity of each atom's bond list
  double form;          // the network bonds only pairs closer than form * b (form keyword)
  bool any_damping;     // some gamma > 0: needs ghost velocities
  double **D, **a, **b, **gamma;
  double **lj1, **lj2, **lj3, **lj4;    // force and energy prefactors
  double **asq, **bsq, **offset;        // contact range, bond range, bond energy shift
  class FixLJBreakBonds *bonds;
  bool full_list;       // the list holds each pair twice (lj/break/gpu): bond one side per row
  std::vector<unsigned char> bonded;    // 1 for each neighbor-list entry that is a bond
  std::vector<bigint> firstbonded;      // offset of each list row in bonded

  virtual void allocate();
  virtual void request_neighbors();
  template <int EVFLAG, int EFLAG, int NEWTON_PAIR> void dispatch();
  template <int EVFLAG, int EFLAG, int NEWTON_PAIR, int DAMP, int TWO_D> void eval();
  void form_network();
  void flag_bonds();
  void prune_network();
  void tally_network();
  void check_box();
  void check_damping();
  double mixed_gamma(int, int) const;
};

}    // namespace LAMMPS_NS

#endif
