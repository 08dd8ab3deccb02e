// lj/break on the device (LAMMPS GPU package, OpenCL or CUDA): the kernels.
// GPL-2.0, like LAMMPS.
//
// One work item per (atom, t_per_atom share of its full neighbor list), so
// each atom decides the breaks of its own side of each bond; the partner's
// row decides the other side from the same distance.  bonded[] holds one
// byte per device neighbor-list slot; k_lj_break_flag fills it from the
// partner lists after every list rebuild, and the force kernels clear the
// bytes of the bonds that break and append (i, j, half the released energy)
// to an event list, the only data the host reads back about bonds.  Where
// the two rows of a bond decided differently (ghost images rounded apart),
// the host breaks the other end too and k_lj_break_unbond clears its byte.

#if defined(NV_KERNEL) || defined(USE_HIP)
#include "lal_aux_fun1.h"
#ifndef _DOUBLE_DOUBLE
_texture( pos_tex,float4);
#else
_texture_2d( pos_tex,int4);
#endif
#define ljb_atomic_inc(p) atomicAdd((p), 1)
#else
#define pos_tex x_
#define ljb_atomic_inc(p) atomic_inc(p)
#endif

// flag each neighbor-list slot whose atom is one of i's bond partners
__kernel void k_lj_break_flag(const __global int *dev_nbor,
                              const __global int *dev_packed,
                              const __global int *restrict tag,
                              const __global int *restrict npartner,
                              const __global int *restrict partner,
                              __global unsigned char *restrict bonded,
                              const int maxbond, const int inum,
                              const int nbor_pitch, const int t_per_atom) {
  int tid, ii, offset;
  atom_info(t_per_atom,ii,tid,offset);
  if (ii<inum) {
    int i, numj, nbor, nbor_end, n_stride;
    nbor_info(dev_nbor,dev_packed,nbor_pitch,t_per_atom,ii,offset,i,numj,
              n_stride,nbor_end,nbor);
    const __global int *mine=partner+i*maxbond;
    const int n=npartner[i];
    for ( ; nbor<nbor_end; nbor+=n_stride) {
      const int t=tag[dev_packed[nbor] & NEIGHMASK];
      unsigned char found=0;
      for (int k=0; k<n; k++)
        if (mine[k]==t) found=1;
      bonded[nbor]=found;
    }
  }
}

// clear the bond bytes of n (row ii, partner tag) pairs: bonds whose other
// end broke on the host's word (pair_lj_break_gpu.cpp), one work item each
__kernel void k_lj_break_unbond(const __global int *dev_nbor,
                                const __global int *dev_packed,
                                const __global int *restrict tag,
                                const __global int *restrict unbond,
                                __global unsigned char *restrict bonded,
                                const int n, const int nbor_pitch,
                                const int t_per_atom) {
  const int k=GLOBAL_ID_X;
  if (k<n) {
    const int ii=unbond[2*k];
    const int t=unbond[2*k+1];
    for (int offset=0; offset<t_per_atom; offset++) {
      int i, numj, nbor, nbor_end, n_stride;
      nbor_info(dev_nbor,dev_packed,nbor_pitch,t_per_atom,ii,offset,i,numj,
                n_stride,nbor_end,nbor);
      for ( ; nbor<nbor_end; nbor+=n_stride)
        if (tag[dev_packed[nbor] & NEIGHMASK]==t) bonded[nbor]=0;
    }
  }
}

// the force loop of one work item; coef1 = (lj1, lj2, b^2, a^2),
// coef2 = (lj3, lj4, bond energy offset, D) and gamma are indexed by mtype
#define LJ_BREAK_LOOP(coef1, coef2, gamma, ntypes)                            \
  if (ii<inum) {                                                              \
    int i, numj, nbor, nbor_end;                                              \
    nbor_info(dev_nbor,dev_packed,nbor_pitch,t_per_atom,ii,offset,i,numj,     \
              n_stride,nbor_end,nbor);                                        \
    numtyp4 ix; fetch4(ix,i,pos_tex);                                         \
    const int itype=ix.w;                                                     \
    numtyp4 iv;                                                               \
    if (damp) iv=v_[i];                                                       \
    for ( ; nbor<nbor_end; nbor+=n_stride) {                                  \
      int j=dev_packed[nbor];                                                 \
      const numtyp factor_lj=sp_lj[sbmask(j)];                                \
      j &= NEIGHMASK;                                                         \
      numtyp4 jx; fetch4(jx,j,pos_tex);                                       \
      const int mtype=itype*(ntypes)+(int)jx.w;                               \
      const numtyp delx=ix.x-jx.x;                                            \
      const numtyp dely=ix.y-jx.y;                                            \
      const numtyp delz=ix.z-jx.z;                                            \
      const numtyp rsq=delx*delx+dely*dely+delz*delz;                         \
      const int is_bond=bonded[nbor];                                         \
      if (rsq>coef1[mtype].z) {                                               \
        if (!is_bond) continue;                                               \
        const int e=ljb_atomic_inc(nevent);                                   \
        if (e<maxevent) {                                                     \
          const numtyp r2inv=ucl_recip(rsq);                                  \
          const numtyp r6inv=r2inv*r2inv*r2inv;                               \
          bonded[nbor]=0;                                                     \
          event_ij[2*e]=i;                                                    \
          event_ij[2*e+1]=j;                                                  \
          event_energy[e]=(acctyp)-0.5*factor_lj*                             \
              (r6inv*(coef2[mtype].x*r6inv-coef2[mtype].y)-coef2[mtype].z);   \
        }                                                                     \
        continue;                                                             \
      }                                                                       \
      if (!is_bond && rsq>=coef1[mtype].w) continue;                          \
      const numtyp r2inv=ucl_recip(rsq);                                      \
      const numtyp r6inv=r2inv*r2inv*r2inv;                                   \
      numtyp force=factor_lj*r6inv*(coef1[mtype].x*r6inv-coef1[mtype].y)*     \
          r2inv;                                                              \
      if (damp) {                                                             \
        const numtyp4 jv=v_[j];                                               \
        const numtyp vr=delx*(iv.x-jv.x)+dely*(iv.y-jv.y)+delz*(iv.z-jv.z);   \
        force-=gamma[mtype]*vr*r2inv;                                         \
      }                                                                       \
      f.x+=delx*force;                                                        \
      f.y+=dely*force;                                                        \
      f.z+=delz*force;                                                        \
      if (EVFLAG && eflag) {                                                  \
        const numtyp shift=is_bond ? coef2[mtype].z : -coef2[mtype].w;        \
        energy+=factor_lj*(r6inv*(coef2[mtype].x*r6inv-coef2[mtype].y)-shift);\
      }                                                                       \
      if (EVFLAG && vflag) {                                                  \
        virial[0]+=delx*delx*force;                                           \
        virial[1]+=dely*dely*force;                                           \
        virial[2]+=delz*delz*force;                                           \
        virial[3]+=delx*dely*force;                                           \
        virial[4]+=delx*delz*force;                                           \
        virial[5]+=dely*delz*force;                                           \
      }                                                                       \
    }                                                                         \
  }

#define LJ_BREAK_ARGS                                                         \
    const __global numtyp4 *restrict x_, const __global numtyp4 *restrict v_, \
    const __global numtyp4 *restrict coef1_in,                                \
    const __global numtyp4 *restrict coef2_in,                                \
    const __global numtyp *restrict gamma_in, const int ntypes,               \
    const __global numtyp *restrict sp_lj_in, const __global int *dev_nbor,   \
    const __global int *dev_packed, __global unsigned char *restrict bonded,  \
    volatile __global int *nevent, __global int *restrict event_ij,           \
    __global acctyp *restrict event_energy, const int maxevent,               \
    __global acctyp4 *restrict ans, __global acctyp *restrict engv,           \
    const int eflag, const int vflag, const int inum, const int nbor_pitch,   \
    const int t_per_atom, const int damp

#define LJ_BREAK_BEGIN                                                        \
  int tid, ii, offset;                                                        \
  atom_info(t_per_atom,ii,tid,offset);                                        \
  int n_stride;                                                               \
  local_allocate_store_pair();                                                \
  acctyp4 f;                                                                  \
  f.x=(acctyp)0; f.y=(acctyp)0; f.z=(acctyp)0;                                \
  acctyp energy, virial[6];                                                   \
  if (EVFLAG) {                                                               \
    energy=(acctyp)0;                                                         \
    for (int k=0; k<6; k++) virial[k]=(acctyp)0;                              \
  }

// any number of types: coefficients from global memory
__kernel void k_lj_break(LJ_BREAK_ARGS) {
  LJ_BREAK_BEGIN
  const __global numtyp *sp_lj=sp_lj_in;
  LJ_BREAK_LOOP(coef1_in, coef2_in, gamma_in, ntypes)
  store_answers(f,energy,virial,ii,inum,tid,t_per_atom,offset,eflag,vflag,
                ans,engv);
}

// up to MAX_SHARED_TYPES types: coefficients staged in local memory
__kernel void k_lj_break_fast(LJ_BREAK_ARGS) {
  LJ_BREAK_BEGIN
  __local numtyp4 coef1[MAX_SHARED_TYPES*MAX_SHARED_TYPES];
  __local numtyp4 coef2[MAX_SHARED_TYPES*MAX_SHARED_TYPES];
  __local numtyp gamma[MAX_SHARED_TYPES*MAX_SHARED_TYPES];
  __local numtyp sp_lj[4];
  if (tid<4) sp_lj[tid]=sp_lj_in[tid];
  if (tid<MAX_SHARED_TYPES*MAX_SHARED_TYPES) {
    coef1[tid]=coef1_in[tid];
    coef2[tid]=coef2_in[tid];
    gamma[tid]=gamma_in[tid];
  }
  __syncthreads();
  LJ_BREAK_LOOP(coef1, coef2, gamma, MAX_SHARED_TYPES)
  store_answers(f,energy,virial,ii,inum,tid,t_per_atom,offset,eflag,vflag,
                ans,engv);
}
