/* -*- c++ -*- ----------------------------------------------------------
   lj/break on the device: the calls between the pair style (LAMMPS side)
   and the LAMMPS_AL library side, which do not share headers.
   GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LAL_LJ_BREAK_EXT_H
#define LAL_LJ_BREAK_EXT_H

#include <cstdio>

// The bond network that compute() hands to the device: the partner lists of
// the nlocal owned atoms (tag of all atoms, npartner, partner rows of
// maxbond IDs), uploaded when refresh is set or the list was rebuilt, and
// the velocities when damping is on (v = nullptr otherwise).
struct LJBreakBondInput {
  bool refresh;
  int nlocal;
  const int *tag;
  const int *npartner;
  const int *partner;
  int maxbond;
  double **v;
};

// ljbreak_gpu_init's code for several lanes (package gpu tpa > 1) on a device
// that runs them neither in lockstep nor with sub-group barriers (PoCL 3.1):
// the library's sum over an atom's lanes would then race (wrong forces)
constexpr int LJBREAK_GPU_UNSAFE_LANES = -101;

// 0 on success, LJBREAK_GPU_UNSAFE_LANES or a GPU_EXTRA::check_flag code;
// gpu_mode is the package's
int ljbreak_gpu_init(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                     double **offset, double **bsq, double **asq, double **D, double **gamma,
                     double *special_lj, int nlocal, int nall, int max_nbors, int maxspecial,
                     double cell_size, int &gpu_mode, FILE *screen);
void ljbreak_gpu_reinit(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                        double **offset, double **bsq, double **asq, double **D,
                        double **gamma);
void ljbreak_gpu_clear();
// forces with host-built lists; returns the number of bond ends that broke on
// this rank, as (i, j) index pairs in *event_ij and half energies in *event_energy
int ljbreak_gpu_compute(int ago, int inum, int nall, double **host_x, int *host_type,
                        int *ilist, int *numj, int **firstneigh, bool eflag, bool vflag,
                        bool eatom, bool vatom, int &host_start, double cpu_time,
                        bool &success, const LJBreakBondInput &bonds, const int **event_ij,
                        const double **event_energy);
// clear the device's bond bytes of n (list row ii, partner tag) pairs (row_tag[2 n]),
// bonds whose other end broke, before the next step's kernel
void ljbreak_gpu_unbond(int n, const int *row_tag);
double ljbreak_gpu_bytes();
double ljbreak_gpu_device_bytes();

#endif
