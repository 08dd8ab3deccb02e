/* -*- c++ -*- ----------------------------------------------------------
   lj/break on the device: the LAMMPS_AL (lib/gpu) side of lj/break/gpu.
   GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LAL_LJ_BREAK_H
#define LAL_LJ_BREAK_H

#include "lal_base_atomic.h"
#include "lal_lj_break_ext.h"

#include <vector>

namespace LAMMPS_AL {

// Forces of lj/break with host-built full neighbor lists.  The bond state
// lives on the device as one byte per neighbor-list slot, rebuilt from the
// host's partner lists when the list is; each step the host reads back only
// the bonds that broke (an event count, then the events).

template <class numtyp, class acctyp>
class LJBreak : public BaseAtomic<numtyp, acctyp> {
 public:
  LJBreak();
  ~LJBreak() override;

  // 0 on success, or a negative GPU_EXTRA::check_flag code
  int init(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
           double **offset, double **bsq, double **asq, double **D, double **gamma,
           double *special_lj, int nlocal, int nall, int max_nbors, int maxspecial,
           double cell_size, double gpu_split, FILE *screen);
  // new coefficients (fix adapt)
  void reinit(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
              double **offset, double **bsq, double **asq, double **D, double **gamma);
  void clear();
  double host_memory_usage() const;
  double device_bytes() const;

  // the pair loop; returns the number of bonds broken on this rank's side,
  // listed in event_ij (i, j pairs of atom indices) and event_energy
  int compute(int ago, int inum, int nall, double **host_x, int *host_type, int *ilist,
              int *numj, int **firstneigh, bool eflag, bool vflag, bool eatom, bool vatom,
              int &host_start, double cpu_time, bool &success,
              const LJBreakBondInput &in);

  // clear the bond bytes of n (list row ii, partner tag) pairs on the device
  void unbond(int n, const int *row_tag);

  std::vector<int> event_ij;
  std::vector<double> event_energy;

 private:
  bool _allocated;
  int _ntypes_dev;     // row length of the type tables on the device
  bool _shared_types;  // tables fit in local memory: k_lj_break_fast
  UCL_D_Vec<numtyp4> coef1, coef2;
  UCL_D_Vec<numtyp> gamma, sp_lj;
  UCL_Kernel k_flag, k_unbond;
  UCL_D_Vec<unsigned char> bonded;
  UCL_D_Vec<int> dev_tag, dev_npartner, dev_partner, dev_unbond;
  UCL_D_Vec<numtyp4> dev_v;
  UCL_H_Vec<numtyp4> host_v;
  UCL_D_Vec<int> dev_nevent, dev_event_ij;
  UCL_D_Vec<acctyp> dev_event_energy;
  UCL_H_Vec<int> host_nevent, host_event_ij;
  UCL_H_Vec<acctyp> host_event_energy;
  int _maxevent;
  const LJBreakBondInput *_in;
  bool _refresh_pending;
  int _eflag, _vflag;    // of the last loop(), for a rerun

  void pack_coefficients(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                         double **offset, double **bsq, double **asq, double **D,
                         double **gamma);
  void refresh_bonds();
  void upload_velocities(int nall);
  int collect_events();
  int loop(const int eflag, const int vflag) override;
};

}    // namespace LAMMPS_AL

#endif
