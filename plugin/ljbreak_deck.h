/* -*- c++ -*- ----------------------------------------------------------
   ljbreak/deck: what an input deck cannot do with LAMMPS's own commands
   (test that a text is a number, find its own folder, create folders
   with their parents on every LAMMPS version). GPL-2.0, like LAMMPS.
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
  void here(const char *);
  void number(const char *);
  void path(const char *);
  void make_folder(const char *);
  void choose(const char *, int, char **);
};

}    // namespace LAMMPS_NS

#endif
