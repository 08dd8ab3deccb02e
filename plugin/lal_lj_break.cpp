/* ----------------------------------------------------------------------
   lj/break on the device: the LAMMPS_AL (lib/gpu) side of lj/break/gpu.
   GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#if defined(USE_OPENCL)
#include "lj_break_cl.h"
#else
#error "lj/break/gpu is built for the OpenCL API of the GPU package only"
#endif

#include "lal_lj_break.h"

#include <algorithm>
#include <cmath>

namespace LAMMPS_AL {
#define LJBreakT LJBreak<numtyp, acctyp>

// first capacity of the event list; it doubles whenever a step needs more
static constexpr int MIN_EVENTS = 1024;

template <class numtyp, class acctyp>
LJBreakT::LJBreak() :
    BaseAtomic<numtyp, acctyp>(), _allocated(false), _ntypes_dev(0), _shared_types(false),
    _maxevent(0), _in(nullptr), _refresh_pending(false), _eflag(0), _vflag(0)
{
}

template <class numtyp, class acctyp>
LJBreakT::~LJBreak()
{
  clear();
}

/* ----------------------------------------------------------------------
   device, neighbor storage and kernels (BaseAtomic), then the tables
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
int LJBreakT::init(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                   double **offset, double **bsq, double **asq, double **D, double **gam,
                   double *special_lj, int nlocal, int nall, int max_nbors, int maxspecial,
                   double cell_size, double gpu_split, FILE *screen)
{
  // the host owns the bond network of the atoms it would compute itself
  if (gpu_split != 1.0) return -8;
  int success = this->init_atomic(nlocal, nall, max_nbors, maxspecial, cell_size, gpu_split,
                                  screen, lj_break, "k_lj_break");
  if (success != 0) return success;
  // The packed list layout for one lane per atom too: the unpacked one copies
  // host lists through a sub-buffer at offset 4 inum bytes, which PoCL 3.1 refuses
  // unless that is a multiple of its alignment (CL_MISALIGNED_SUB_BUFFER_OFFSET).
  this->nbor->packing(true);
  this->_nbor_data = &(this->nbor->dev_packed);
  if (this->_threads_per_atom > 1 && this->ucl_device->device_type() == UCL_CPU &&
      !this->ucl_device->has_subgroup_support())
    return LJBREAK_GPU_UNSAFE_LANES;

  k_flag.set_function(*this->pair_program, "k_lj_break_flag");
  k_unbond.set_function(*this->pair_program, "k_lj_break_unbond");

  const int max_shared_types = this->device->max_shared_types();
  _shared_types = ntypes <= max_shared_types && this->_block_size >= max_shared_types;
  _ntypes_dev = _shared_types ? max_shared_types : ntypes;
  const int n2 = _ntypes_dev * _ntypes_dev;
  coef1.alloc(n2, *(this->ucl_device), UCL_READ_ONLY);
  coef2.alloc(n2, *(this->ucl_device), UCL_READ_ONLY);
  gamma.alloc(n2, *(this->ucl_device), UCL_READ_ONLY);
  pack_coefficients(ntypes, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gam);

  UCL_H_Vec<double> view;
  sp_lj.alloc(4, *(this->ucl_device), UCL_READ_ONLY);
  view.view(special_lj, 4, *(this->ucl_device));
  ucl_copy(sp_lj, view, false);

  _maxevent = std::max(MIN_EVENTS, nlocal / 16);
  dev_nevent.alloc(1, *(this->ucl_device), UCL_READ_WRITE);
  host_nevent.alloc(1, *(this->ucl_device), UCL_READ_ONLY);
  dev_event_ij.alloc(2 * _maxevent, *(this->ucl_device), UCL_READ_WRITE);
  dev_event_energy.alloc(_maxevent, *(this->ucl_device), UCL_READ_WRITE);
  host_event_ij.alloc(2 * _maxevent, *(this->ucl_device), UCL_READ_ONLY);
  host_event_energy.alloc(_maxevent, *(this->ucl_device), UCL_READ_ONLY);
  // a stand-in argument until damping needs velocities
  dev_v.alloc(1, *(this->ucl_device), UCL_READ_ONLY);

  _allocated = true;
  this->_max_bytes = coef1.row_bytes() + coef2.row_bytes() + gamma.row_bytes() +
      sp_lj.row_bytes() + dev_event_ij.row_bytes() + dev_event_energy.row_bytes();
  return 0;
}

/* ---------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::pack_coefficients(int ntypes, double **lj1, double **lj2, double **lj3,
                                 double **lj4, double **offset, double **bsq, double **asq,
                                 double **D, double **gam)
{
  const int n2 = _ntypes_dev * _ntypes_dev;
  UCL_H_Vec<numtyp> buffer(4 * n2, *(this->ucl_device), UCL_WRITE_ONLY);
  for (int k = 0; k < 4 * n2; k++) buffer[k] = 0.0;
  this->atom->type_pack4(ntypes, _ntypes_dev, coef1, buffer, lj1, lj2, bsq, asq);
  this->atom->type_pack4(ntypes, _ntypes_dev, coef2, buffer, lj3, lj4, offset, D);
  this->atom->type_pack1(ntypes, _ntypes_dev, gamma, buffer, gam);
}

/* ---------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::reinit(int ntypes, double **lj1, double **lj2, double **lj3, double **lj4,
                      double **offset, double **bsq, double **asq, double **D, double **gam)
{
  pack_coefficients(ntypes, lj1, lj2, lj3, lj4, offset, bsq, asq, D, gam);
}

/* ---------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::clear()
{
  if (!_allocated) return;
  _allocated = false;
  coef1.clear();
  coef2.clear();
  gamma.clear();
  sp_lj.clear();
  bonded.clear();
  dev_tag.clear();
  dev_npartner.clear();
  dev_partner.clear();
  dev_unbond.clear();
  dev_v.clear();
  host_v.clear();
  dev_nevent.clear();
  dev_event_ij.clear();
  dev_event_energy.clear();
  host_nevent.clear();
  host_event_ij.clear();
  host_event_energy.clear();
  k_flag.clear();
  k_unbond.clear();
  this->clear_atomic();
}

/* ---------------------------------------------------------------------- */

template <class numtyp, class acctyp>
double LJBreakT::host_memory_usage() const
{
  return this->host_memory_usage_atomic() + sizeof(LJBreak<numtyp, acctyp>) +
      host_v.row_bytes() + host_event_ij.row_bytes() + host_event_energy.row_bytes();
}

/* ----------------------------------------------------------------------
   this style's device buffers beyond BaseAtomic's atoms, lists and answers
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
double LJBreakT::device_bytes() const
{
  return bonded.row_bytes() + dev_tag.row_bytes() + dev_npartner.row_bytes() +
      dev_partner.row_bytes() + dev_unbond.row_bytes() + dev_v.row_bytes() + dev_event_ij.row_bytes() +
      dev_event_energy.row_bytes() + coef1.row_bytes() + coef2.row_bytes() + gamma.row_bytes();
}

/* ----------------------------------------------------------------------
   grow a device vector to hold at least n (with headroom); true if it grew
------------------------------------------------------------------------- */

template <class T>
static bool reserve(UCL_D_Vec<T> &vec, size_t n, UCL_Device &dev)
{
  if (vec.numel() >= n) return false;
  vec.clear();
  vec.alloc(n + n / 8 + 16, dev, UCL_READ_WRITE);
  return true;
}

/* ----------------------------------------------------------------------
   BaseAtomic's host-list pair loop, then the bonds that broke
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
int LJBreakT::compute(int ago, int inum, int nall, double **host_x, int *host_type, int *ilist,
                      int *numj, int **firstneigh, bool eflag, bool vflag, bool eatom,
                      bool vatom, int &host_start, double cpu_time, bool &success,
                      const LJBreakBondInput &in)
{
  _in = &in;
  _refresh_pending = in.refresh || ago == 0;
  event_ij.clear();
  event_energy.clear();
  BaseAtomic<numtyp, acctyp>::compute(ago, inum, nall, host_x, host_type, ilist, numj,
                                      firstneigh, eflag, vflag, eatom, vatom, host_start,
                                      cpu_time, success);
  if (!success || inum == 0) return 0;
  return collect_events();
}

/* ----------------------------------------------------------------------
   partner lists to the device, then one byte per list slot
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::refresh_bonds()
{
  UCL_Device &dev = *(this->ucl_device);
  const int nall = this->atom->nall();
  const int nlocal = _in->nlocal;
  const int maxbond = _in->maxbond;
  reserve(dev_tag, nall, dev);
  reserve(dev_npartner, nlocal, dev);
  reserve(dev_partner, (size_t) nlocal * maxbond, dev);
  if (reserve(bonded, this->_nbor_data->numel(), dev))
    this->_max_bytes = std::max(this->_max_bytes, device_bytes());

  UCL_H_Vec<int> view;
  view.view(const_cast<int *>(_in->tag), nall, dev);
  ucl_copy(dev_tag, view, nall, true);
  view.view(const_cast<int *>(_in->npartner), nlocal, dev);
  ucl_copy(dev_npartner, view, nlocal, true);
  view.view(const_cast<int *>(_in->partner), (size_t) nlocal * maxbond, dev);
  ucl_copy(dev_partner, view, (size_t) nlocal * maxbond, true);
  // the viewed host arrays stay as they are until collect_events() has read
  // this step's events back, after these copies in the device's queue

  const int BX = this->block_size();
  const int GX = static_cast<int>(
      ceil(static_cast<double>(this->ans->inum()) / (BX / this->_threads_per_atom)));
  int ainum = this->ans->inum();
  int nbor_pitch = this->nbor->nbor_pitch();
  k_flag.set_size(GX, BX);
  k_flag.run(&this->nbor->dev_nbor, &this->_nbor_data->begin(), &dev_tag, &dev_npartner,
             &dev_partner, &bonded, &maxbond, &ainum, &nbor_pitch, &this->_threads_per_atom);
}

/* ----------------------------------------------------------------------
   after this step's kernel (queued behind it): the tags and the list are
   those of refresh_bonds(), valid until the next rebuild refreshes them all
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::unbond(int n, const int *row_tag)
{
  if (n == 0) return;
  UCL_Device &dev = *(this->ucl_device);
  reserve(dev_unbond, 2 * (size_t) n, dev);
  UCL_H_Vec<int> view;
  view.view(const_cast<int *>(row_tag), 2 * n, dev);
  // blocking: the caller's array may go once this returns
  ucl_copy(dev_unbond, view, 2 * n, false);

  const int BX = this->block_size();
  const int GX = (n + BX - 1) / BX;
  int nbor_pitch = this->nbor->nbor_pitch();
  k_unbond.set_size(GX, BX);
  k_unbond.run(&this->nbor->dev_nbor, &this->_nbor_data->begin(), &dev_tag, &dev_unbond,
               &bonded, &n, &nbor_pitch, &this->_threads_per_atom);
}

/* ---------------------------------------------------------------------- */

template <class numtyp, class acctyp>
void LJBreakT::upload_velocities(int nall)
{
  UCL_Device &dev = *(this->ucl_device);
  if (host_v.numel() < (size_t) nall) {
    host_v.clear();
    host_v.alloc(nall + nall / 8 + 16, dev, UCL_WRITE_ONLY);
  }
  reserve(dev_v, nall, dev);
  double **v = _in->v;
  for (int i = 0; i < nall; i++) {
    host_v[i].x = v[i][0];
    host_v[i].y = v[i][1];
    host_v[i].z = v[i][2];
    host_v[i].w = 0.0;
  }
  ucl_copy(dev_v, host_v, nall, false);
}

/* ----------------------------------------------------------------------
   the kernels: bond bytes after a rebuild, then forces and breaks
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
int LJBreakT::loop(const int eflag, const int vflag)
{
  if (_refresh_pending) {
    refresh_bonds();
    _refresh_pending = false;
  }
  // velocities of this step: forces are computed before the atoms move again
  if (_in->v) upload_velocities(this->atom->nall());
  _eflag = eflag;
  _vflag = vflag;
  dev_nevent.zero();

  const int BX = this->block_size();
  const int GX = static_cast<int>(
      ceil(static_cast<double>(this->ans->inum()) / (BX / this->_threads_per_atom)));
  int ainum = this->ans->inum();
  int nbor_pitch = this->nbor->nbor_pitch();
  int ntypes = _ntypes_dev;
  int damp = _in->v != nullptr;
  UCL_Kernel *kernel = _shared_types ? this->k_pair_sel : &this->k_pair;
  this->time_pair.start();
  kernel->set_size(GX, BX);
  kernel->run(&this->atom->x, &dev_v, &coef1, &coef2, &gamma, &ntypes, &sp_lj,
              &this->nbor->dev_nbor, &this->_nbor_data->begin(), &bonded, &dev_nevent,
              &dev_event_ij, &dev_event_energy, &_maxevent, &this->ans->force,
              &this->ans->engv, &eflag, &vflag, &ainum, &nbor_pitch,
              &this->_threads_per_atom, &damp);
  this->time_pair.stop();
  return GX;
}

/* ----------------------------------------------------------------------
   read the breaks back; when more broke than the list holds, grow it and
   run the step's kernel again: its forces are the same, and it lists the
   breaks that did not fit (those already listed are no longer bonds)
------------------------------------------------------------------------- */

template <class numtyp, class acctyp>
int LJBreakT::collect_events()
{
  UCL_Device &dev = *(this->ucl_device);
  for (;;) {
    ucl_copy(host_nevent, dev_nevent, 1, false);
    const int n = host_nevent[0];
    const int got = std::min(n, _maxevent);
    if (got > 0) {
      ucl_copy(host_event_ij, dev_event_ij, 2 * got, false);
      ucl_copy(host_event_energy, dev_event_energy, got, false);
      event_ij.insert(event_ij.end(), host_event_ij.begin(), host_event_ij.begin() + 2 * got);
      event_energy.insert(event_energy.end(), host_event_energy.begin(),
                          host_event_energy.begin() + got);
    }
    if (n <= _maxevent) break;
    _maxevent = 2 * n;
    dev_event_ij.clear();
    dev_event_energy.clear();
    host_event_ij.clear();
    host_event_energy.clear();
    dev_event_ij.alloc(2 * _maxevent, dev, UCL_READ_WRITE);
    dev_event_energy.alloc(_maxevent, dev, UCL_READ_WRITE);
    host_event_ij.alloc(2 * _maxevent, dev, UCL_READ_ONLY);
    host_event_energy.alloc(_maxevent, dev, UCL_READ_ONLY);
    loop(_eflag, _vflag);
  }
  return static_cast<int>(event_energy.size());
}

template class LJBreak<PRECISION, ACC_PRECISION>;
}    // namespace LAMMPS_AL
