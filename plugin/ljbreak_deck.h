/* -*- c++ -*- ----------------------------------------------------------
   ljbreak/deck: what an input deck cannot do with LAMMPS's own commands
   (test that a text is a number or an integer in range, refuse variables
   it does not know, find its own folder, test and create folders with
   their parents on every LAMMPS version, drop the default log of a check).
   GPL-2.0, like LAMMPS.
------------------------------------------------------------------------- */

#ifndef LJBREAK_DECK_H
#define LJBREAK_DECK_H

#include "command.h"

#include <string>

namespace LAMMPS_NS {

class LJBreakDeck : public Command {
 public:
  static constexpr const char *STYLE = "ljbreak/deck";
  LJBreakDeck(class LAMMPS *lmp) : Command(lmp) {}
  void command(int, char **) override;

 private:
  std::string label;
  [[noreturn]] void refuse(const std::string &);
  double lo = 0.0, hi = 0.0;    // number: magnitude window (within), integer: range
  void here(const char *);
  void number(const char *);
  void integer(const char *);
  void known(int, char **);
  void path(const char *);
  void writable(const char *);
  void length(const char *, int, char **);
  void make_folder(const char *);
  void drop_log();
  void choose(const char *, int, char **);
};

}    // namespace LAMMPS_NS

#endif
