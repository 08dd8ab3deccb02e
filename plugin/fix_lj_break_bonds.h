/* -*- c++ -*- ----------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LMP_FIX_LJ_BREAK_BONDS_H
#define LMP_FIX_LJ_BREAK_BONDS_H

#include "fix.h"

#include <vector>

namespace LAMMPS_NS {

// Internal fix of pair style lj/break: the per-atom bond network.
// Each owned atom keeps the IDs of its intact bond partners, its bond count
// at network formation and the energy its broken bonds released, and carries
// them when it migrates and through restart files.  A bond is stored on both
// atoms.  A change decided on a rank that does not own the partner is queued
// as a record and applied by sync(), which every rank calls together.

class FixLJBreakBonds : public Fix {
 public:
  static constexpr const char *ID = "LJ_BREAK_BONDS";       // the one instance, made by lj/break
  static constexpr const char *STYLE = "LJ_BREAK_BONDS";

  FixLJBreakBonds(class LAMMPS *, int, char **);
  ~FixLJBreakBonds() override;
  int setmask() override;
  void init() override;
  void post_run() override;
  void write_restart(FILE *) override;
  void restart(char *) override;

  double memory_usage() override;
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;

  // slot of partner ID t in atom i's list, or -1
  int find_partner(int i, tagint t) const
  {
    const tagint *p = partner[i];
    const int n = npartner[i];
    for (int k = 0; k < n; k++)
      if (p[k] == t) return k;
    return -1;
  }

  void clear_network();
  void add_partner(int i, tagint t);
  void remove_slot(int i, int slot);
  void queue_add(tagint target, tagint t);
  void queue_break(tagint target, tagint t, double energy);
  void count_break(double energy);
  // an atom's side of a bond that a BREAK record removed (the record's
  // sender had broken its side; this one had not)
  struct Removal {
    int i;
    tagint partner;
    double energy;
  };
  void sync(std::vector<Removal> *removed = nullptr);
  void forget_bond(int i, int slot);
  bool renumbered();
  void share_selftags();
  void adopt_tags();

  int pending_breaks() const { return npending_breaks; }
  // this rank's share of the global totals (rank 0 carries the synced part)
  double broken_share() const;
  double released_share() const;

  bool formed;       // true once the network of this pair style definition exists
  int maxbond;       // capacity of partner lists
  int *npartner;     // intact bonds of each atom
  int *nbond0;       // bonds of each atom in the network (damage denominator)
  double *released;  // energy released by each atom's broken bonds (half per bond)
  tagint **partner;  // IDs of intact bond partners
  tagint *selftag;   // the atom's ID when its partners were recorded (renumbering check)

 private:
  enum { ADD = 0, BREAK = 1 };
  struct Record {
    tagint target, partner;
    double energy;
    int op;
  };
  std::vector<Record> records;  // changes for atoms that other ranks may own
  int npending_breaks;
  // breaks counted on this rank since the last sync, and the global totals
  // up to it (identical on all ranks); atoms may be deleted, counts may not
  double nbroken_local, released_local, nbroken_total, released_total;
  // an atom of this rank that had no room for a bond (0: none); sync() reports it on all ranks
  tagint overflow_tag;

  bool apply(const Record &, int i);
  void report_overflow();
};

}    // namespace LAMMPS_NS

#endif
