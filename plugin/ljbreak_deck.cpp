/* ----------------------------------------------------------------------
   ljbreak/deck LABEL KEYWORD NAME ...

     here NAME      string variable NAME = the folder of the input file being
                    read (its includes lie beside it)
     number NAME... each NAME that is defined holds a decimal number
                    (2, -0.5, .5, 1e-3; not +1, 1,5, 1 5, nan, inf, 0x10)
     path NAME...   each NAME that is defined holds a path without spaces,
                    quotes or other characters that LAMMPS or a shell reads
     mkdir NAME...  create the folder each NAME holds, with its parents
     getenv NAME CHOICE...
                    string variable NAME = the first CHOICE that is set: ENV, the
                    value of that environment variable, or ENV/PATH, that value
                    followed by /PATH (an empty value is not set)

   A refusal prints "ERROR: LABEL: NAME = VALUE: ..." and stops with exit
   status 1, as the deck's own "print" + "quit 1" checks do.
------------------------------------------------------------------------- */

#include "ljbreak_deck.h"

#include "comm.h"
#include "error.h"
#include "input.h"
#include "ljbreak_version.h"
#include "utils.h"
#include "variable.h"
#if LJBREAK_LAMMPS_VERSION_NUMBER >= 20220217
#include "platform.h"
#endif

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <sys/stat.h>

using namespace LAMMPS_NS;


// a path character outside this set is refused: spaces split LAMMPS's words, quotes,
// $ and # are LAMMPS syntax, "," and ")" end is_file()'s argument, the rest is the shell's
static const char *PATH_CHARS =
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789/._-+@%=:~";

static std::string describe(char c)
{
  if (c == ' ') return "a space";
  if (c == '\t') return "a tab";
  if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126)
    return fmt::format("the byte 0x{:02x}", static_cast<unsigned char>(c));
  return fmt::format("'{}'", c);
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::command(int narg, char **arg)
{
  if (narg < 3) error->all(FLERR, "Illegal ljbreak/deck command: ljbreak/deck LABEL KEYWORD NAME ...");
  label = arg[0];
  const std::string keyword = arg[1];
  void (LJBreakDeck::*check)(const char *) = nullptr;
  if (keyword == "here") {
    if (narg != 3) error->all(FLERR, "Illegal ljbreak/deck here command: one variable name");
    check = &LJBreakDeck::here;
  } else if (keyword == "number") {
    check = &LJBreakDeck::number;
  } else if (keyword == "path") {
    check = &LJBreakDeck::path;
  } else if (keyword == "mkdir") {
    check = &LJBreakDeck::make_folder;
  } else if (keyword == "getenv") {
    if (narg < 4) error->all(FLERR, "Illegal ljbreak/deck getenv command: NAME CHOICE ...");
    return choose(arg[2], narg - 3, arg + 3);
  } else {
    error->all(FLERR, "Illegal ljbreak/deck command: unknown keyword {}", keyword);
  }
  for (int i = 2; i < narg; i++) (this->*check)(arg[i]);
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::refuse(const std::string &message)
{
  if (comm->me == 0) utils::logmesg(lmp, "ERROR: {}: {}\n", label, message);
  error->done(1);
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::here(const char *name)
{
  // only rank 0 reads the input file; the others get its folder from there
  std::string folder;
  if (comm->me == 0) {
    char buf[4096];
#if LJBREAK_LAMMPS_VERSION_NUMBER >= 20220217
    folder = platform::path_dirname(platform::guesspath(infile, buf, sizeof(buf)));
#else
    folder = utils::path_dirname(utils::guesspath(buf, sizeof(buf), infile));
#endif
  }
  int n = folder.size();
  MPI_Bcast(&n, 1, MPI_INT, 0, world);
  folder.resize(n);
  MPI_Bcast(&folder[0], n, MPI_CHAR, 0, world);
  const auto bad = folder.find_first_not_of(PATH_CHARS);
  if (bad != std::string::npos)
    refuse(fmt::format("the deck's folder {} holds {}, which LAMMPS cannot pass to include; "
                       "copy the deck's files to another folder",
                       folder, describe(folder[bad])));
  char *args[3] = {const_cast<char *>(name), const_cast<char *>("string"), &folder[0]};
  input->variable->set(3, args);
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::number(const char *name)
{
  static const std::regex decimal("-?([0-9]+[.]?[0-9]*|[.][0-9]+)([eE][+-]?[0-9]+)?");
  const char *value = input->variable->retrieve(name);
  if (!value) return;
  if (!std::regex_match(value, decimal)) refuse(fmt::format("{} = {}: not a number", name, value));
  utils::numeric(FLERR, value, true, lmp);
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::path(const char *name)
{
  const char *value = input->variable->retrieve(name);
  if (!value) return;
  const std::string text = value;
  if (text.empty()) refuse(fmt::format("{} = : an empty path", name));
  const auto bad = text.find_first_not_of(PATH_CHARS);
  if (bad != std::string::npos)
    refuse(fmt::format("{} = {}: holds {}; a path may hold letters, digits and {}", name, text,
                       describe(text[bad]), PATH_CHARS + 62));
}

/* ----------------------------------------------------------------------
   the environment is the same on every rank (mpirun passes it on), so no
   broadcast; the value is set as it is, spaces and quotes included, for
   the path check to name
------------------------------------------------------------------------- */

void LJBreakDeck::choose(const char *name, int nchoice, char **choice)
{
  for (int i = 0; i < nchoice; i++) {
    const std::string text = choice[i];
    const auto slash = text.find('/');
    const char *value = getenv(text.substr(0, slash).c_str());
    if (!value || !*value) continue;
    std::string path = value;
    if (slash != std::string::npos) path += text.substr(slash);
    char *args[3] = {const_cast<char *>(name), const_cast<char *>("string"), &path[0]};
    input->variable->set(3, args);
    return;
  }
  refuse(fmt::format("{}: none of these environment variables is set", name));
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::make_folder(const char *name)
{
  const char *value = input->variable->retrieve(name);
  if (!value) error->all(FLERR, "ljbreak/deck mkdir: no variable {}", name);
  const std::string folder = value;
  int err = 0;
  if (comm->me == 0) {
    // mkdir -p: each parent in turn (2021's "shell mkdir" creates no parents)
    for (auto end = folder.find('/', 1); !err; end = folder.find('/', end + 1)) {
      const std::string part = folder.substr(0, end);
      if (::mkdir(part.c_str(), 0777) != 0 && errno != EEXIST) err = errno;
      if (end == std::string::npos) break;
    }
    struct stat st;
    if (!err && (stat(folder.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))) err = ENOTDIR;
  }
  MPI_Bcast(&err, 1, MPI_INT, 0, world);
  if (err)
    refuse(fmt::format("{} = {}: cannot create this folder: {}", name, folder, strerror(err)));
}
