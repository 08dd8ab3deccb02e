/* -*- c++ -*- ----------------------------------------------------------
   The plugin interface of LAMMPS's PLUGIN package (plugin load and
   LAMMPS_PLUGIN_PATH).  Neither the Debian nor the PyPI LAMMPS ships
   lammpsplugin.h, so its C declarations are restated here; the layout is
   the one LAMMPS has kept since the PLUGIN package appeared (2021).
------------------------------------------------------------------------- */

#ifndef LJBREAK_LAMMPSPLUGIN_ABI_H
#define LJBREAK_LAMMPSPLUGIN_ABI_H

extern "C" {
typedef void *(lammpsplugin_factory1)(void *);
typedef void *(lammpsplugin_factory2)(void *, int, char **);

typedef struct {
  const char *version;    // LAMMPS version string the plugin was built for
  const char *style;      // "pair", "fix", "compute", ...
  const char *name;       // style name
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;    // pair, bond, ... styles: creator(lmp)
    lammpsplugin_factory2 *v2;    // fix and compute styles: creator(lmp, narg, arg)
  } creator;
  void *handle;    // dlopen() handle, filled in by LAMMPS
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
}

#endif
