/* ----------------------------------------------------------------------
   lj/break: bonded-particle Lennard-Jones pair style with irreversible
   bond breaking, as a LAMMPS plugin.  GPL-2.0, like LAMMPS.

   Two ways in: lammpsplugin_init() for a LAMMPS with the PLUGIN package
   (plugin load, LAMMPS_PLUGIN_PATH), and ljbreak_register() for one
   without it (Debian's 2021 build), which the Python side calls.
------------------------------------------------------------------------- */

#include "lammpsplugin_abi.h"

#include "compute_lj_break_atom.h"
#include "fix_lj_break_bonds.h"
#include "force.h"
#include "input.h"
#include "lammps.h"
#include "ljbreak_deck.h"
#include "ljbreak_version.h"
#include "modify.h"
#include "pair_lj_break.h"
#include "variable.h"
#ifdef LJBREAK_GPU
#include "pair_lj_break_gpu.h"
#endif

using namespace LAMMPS_NS;

static const char *AUTHOR = "ljbreak developers";
#define LJBREAK_INFO(what) \
  what " v" LJBREAK_VERSION " (git " LJBREAK_GIT_REVISION "), built for LAMMPS " \
       LJBREAK_LAMMPS_VERSION_STRING

static Pair *pair_creator(LAMMPS *lmp)
{
  return new PairLJBreak(lmp);
}

#ifdef LJBREAK_GPU
static Pair *pair_gpu_creator(LAMMPS *lmp)
{
  return new PairLJBreakGPU(lmp);
}
#endif

static Fix *fix_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new FixLJBreakBonds(lmp, narg, arg);
}

static Compute *compute_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new ComputeLJBreakAtom(lmp, narg, arg);
}

static Command *deck_creator(LAMMPS *lmp)
{
  return new LJBreakDeck(lmp);
}

// string variable ljbreak_version: an input deck tests with is_defined() that the plugin
// is loaded, and logs it. LAMMPS leaves a deck no other test: is_available(command, NAME)
// and is_available(pair, NAME) stop with "Unknown category" for a style that is missing
// (2021 and 2025 alike), is_available(feature, ...) knows only LAMMPS's own features, and
// a missing command is an error ("Unknown command") that no deck can catch
static void announce(LAMMPS *lmp)
{
  char name[] = "ljbreak_version", style[] = "string", value[] = LJBREAK_VERSION;
  char *args[3] = {name, style, value};
  lmp->input->variable->set(3, args);
}

/* ---------------------------------------------------------------------- */

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = LJBREAK_LAMMPS_VERSION_STRING;
  plugin.author = AUTHOR;
  plugin.handle = handle;

  plugin.style = "pair";
  plugin.name = "lj/break";
  plugin.info = LJBREAK_INFO("lj/break pair style: Lennard-Jones bonds that break irreversibly at b");
  plugin.creator.v1 = (lammpsplugin_factory1 *) &pair_creator;
  (*register_plugin)(&plugin, lmp);

#ifdef LJBREAK_GPU
  plugin.name = "lj/break/gpu";
  plugin.info = LJBREAK_INFO("lj/break/gpu pair style: lj/break on the device (GPU package)");
  plugin.creator.v1 = (lammpsplugin_factory1 *) &pair_gpu_creator;
  (*register_plugin)(&plugin, lmp);
#endif

  plugin.style = "fix";
  plugin.name = FixLJBreakBonds::STYLE;
  plugin.info = LJBREAK_INFO("internal fix of lj/break: the per-atom bond network");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &fix_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "compute";
  plugin.name = "lj/break/atom";
  plugin.info = LJBREAK_INFO("lj/break/atom compute: per-atom intact and broken bonds, damage");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &compute_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "command";
  plugin.name = LJBreakDeck::STYLE;
  plugin.info = LJBREAK_INFO("ljbreak/deck command: number and path checks, folders, of a deck");
  plugin.creator.v1 = (lammpsplugin_factory1 *) &deck_creator;
  (*register_plugin)(&plugin, lmp);
  announce(static_cast<LAMMPS *>(lmp));
}

/* ----------------------------------------------------------------------
   for a LAMMPS without PLUGIN: enter the creators in the style maps
   directly; returns 0
------------------------------------------------------------------------- */

extern "C" int ljbreak_register(void *ptr)
{
  auto lmp = static_cast<LAMMPS *>(ptr);
  (*lmp->force->pair_map)["lj/break"] = &pair_creator;
#ifdef LJBREAK_GPU
  (*lmp->force->pair_map)["lj/break/gpu"] = &pair_gpu_creator;
#endif
  (*lmp->modify->fix_map)[FixLJBreakBonds::STYLE] = &fix_creator;
  (*lmp->modify->compute_map)["lj/break/atom"] = &compute_creator;
  (*lmp->input->command_map)[LJBreakDeck::STYLE] = &deck_creator;
  announce(lmp);
  return 0;
}

/* ---------------------------------------------------------------------- */

extern "C" const char *ljbreak_info()
{
  return LJBREAK_INFO("lj/break");
}
