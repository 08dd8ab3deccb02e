/* -*- c++ -*- ----------------------------------------------------------
   lj/break: the pair interaction of one pair, shared by the force loop
   (PairLJBreak::eval), single() and lj/break/gpu's correction of a bond
   broken on the host (PairLJBreakGPU::unpull).  GPL-2.0, like LAMMPS.

   In lj/cut's form, with r6inv = 1/r^6 and the prefactors of
   PairLJBreak::init_one (lj1 = 12 D a^12, lj2 = 12 D a^6, lj3 = D a^12,
   lj4 = 2 D a^6):  Pi(r) = r6inv (lj3 r6inv - lj4) and
   f(r)/r = -Pi'(r)/r = r6inv (lj1 r6inv - lj2) / r^2.
------------------------------------------------------------------------- */

#ifndef LMP_LJ_BREAK_KERNEL_H
#define LMP_LJ_BREAK_KERNEL_H

namespace LAMMPS_NS {
namespace LJBreakKernel {

  // 1/r^6 from 1/r^2
  inline double r6inv(double r2inv)
  {
    return r2inv * r2inv * r2inv;
  }

  // the conservative force over r, scaled by the special factor (in the force loop's order
  // of products; the device's kernel takes factor_lj * r6inv first, the same number for
  // factor_lj = 1, which every pair of an atomic system has)
  inline double fpair(double factor_lj, double r2inv, double r6inv, double lj1, double lj2)
  {
    return factor_lj * (r6inv * (lj1 * r6inv - lj2)) * r2inv;
  }

  // what the damping -gamma (v_ij . e_ij) e_ij takes off the force over r, from
  // vr = v_ij . r_ij: subtracted, as a negative sum would cost a sign flip per pair
  inline double damping(double gamma, double vr, double r2inv)
  {
    return gamma * vr * r2inv;
  }

  // the energy, shifted: by offset for a bond, by Pi(a) = -D for a contact
  inline double energy(double factor_lj, double r6inv, double lj3, double lj4, double shift)
  {
    return factor_lj * (r6inv * (lj3 * r6inv - lj4) - shift);
  }

}    // namespace LJBreakKernel
}    // namespace LAMMPS_NS

#endif
