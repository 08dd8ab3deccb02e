/* ----------------------------------------------------------------------
   ljbreak/deck LABEL KEYWORD NAME ...

     here NAME      string variable NAME = the folder of the input file being
                    read (its includes lie beside it)
     number [within LO HI] NAME...
                    each NAME that is defined holds a decimal number
                    (2, -0.5, .5, 1e-3; not +1, 1,5, 1 5, nan, inf, 0x10) that
                    a double holds (no overflow, underflow or subnormal) and,
                    with within, 0 or of magnitude LO to HI
     integer LO HI NAME...
                    each NAME that is defined holds an integer (digits only)
                    from LO to HI
     known EXTRA NAME...
                    every variable defined now is EXTRA, a NAME, a word of
                    the value of EXTRA (the user's own variables) or the
                    plugin's ljbreak_version: a misspelt -var is refused
     path NAME...   each NAME that is defined holds a path without spaces,
                    quotes or other characters that LAMMPS or a shell reads
     writable NAME...
                    the folder each NAME holds can be created or written: no
                    part is a file or a dangling symbolic link, none is longer
                    than NAME_MAX, the whole not than PATH_MAX, and the last
                    part that exists is writable; nothing is created
     length NAME FILE...
                    each FILE that the run writes in the folder NAME holds
                    fits in PATH_MAX and NAME_MAX
     mkdir NAME...  create the folder each NAME holds, with its parents, and
                    check that a file can be created in it
     droplog        close and remove the log file if it is ./log.lammps as
                    LAMMPS opened it at start-up and a screen shows the output
                    (-var stage check: a check leaves no file behind)
     getenv NAME CHOICE...
                    string variable NAME = the first CHOICE that is set: ENV, the
                    value of that environment variable, or ENV/PATH, that value
                    followed by /PATH (an empty value is not set)

   A refusal is a LAMMPS error, "ERROR: LABEL: NAME = VALUE: ...": lmp
   stops with exit status 1, and a LAMMPS built with exceptions (the 2025
   one) raises it in a Python caller, whose interpreter lives on.

   Why these live here and not in the deck's own commands: LAMMPS 2021 and
   2025 have no test that a text is a number (formulas read "1,5" as 1 or
   stop with a syntax error), no list of defined variables, no name of the
   input file being read, no length of a string, no test that a folder can
   be written (is_file() tests only that a file can be read); "shell mkdir"
   creates no parents on 2021, and a failed "shell mkdir" or "shell 'mkdir
   -p ...'" is only a warning, found later as a log that cannot be opened.
   A "variable NAME getenv ENV" gives the empty text for an unset ENV, and
   choosing between two would need an "if" on its text, which a value
   holding a space or a quote breaks before the path check can name it.
   "log none" closes the log but nothing tells the deck which file LAMMPS
   opened, so only here can droplog remove the default log and no other.
------------------------------------------------------------------------- */

#include "ljbreak_deck.h"

#include "comm.h"
#include "error.h"
#include "input.h"
#include "ljbreak_version.h"
#include "universe.h"
#include "utils.h"
#include "variable.h"
#if LJBREAK_LAMMPS_VERSION_NUMBER >= 20220217
#include "platform.h"
#endif

#include <cerrno>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <regex>
#include <set>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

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
  if (narg < 2) error->all(FLERR, "Illegal ljbreak/deck command: ljbreak/deck LABEL KEYWORD NAME ...");
  label = arg[0];
  const std::string keyword = arg[1];
  if (keyword == "droplog") {
    if (narg != 2) error->all(FLERR, "Illegal ljbreak/deck command: droplog takes no arguments");
    return drop_log();
  }
  if (narg < 3) error->all(FLERR, "Illegal ljbreak/deck command: {} NAME ...", keyword);
  void (LJBreakDeck::*check)(const char *) = nullptr;
  int first = 2;
  if (keyword == "here") {
    if (narg != 3) error->all(FLERR, "Illegal ljbreak/deck command: here takes one variable name");
    check = &LJBreakDeck::here;
  } else if (keyword == "number") {
    check = &LJBreakDeck::number;
    if (strcmp(arg[2], "within") == 0) {
      if (narg < 5) error->all(FLERR, "Illegal ljbreak/deck command: number within LO HI NAME ...");
      lo = utils::numeric(FLERR, arg[3], false, lmp);
      hi = utils::numeric(FLERR, arg[4], false, lmp);
      if (!(lo > 0 && hi >= lo))
        error->all(FLERR, "Illegal ljbreak/deck command: number within LO HI needs 0 < LO <= HI");
      first = 5;
    }
  } else if (keyword == "integer") {
    if (narg < 5) error->all(FLERR, "Illegal ljbreak/deck command: integer LO HI NAME ...");
    lo = utils::numeric(FLERR, arg[2], false, lmp);
    hi = utils::numeric(FLERR, arg[3], false, lmp);
    check = &LJBreakDeck::integer;
    first = 4;
  } else if (keyword == "known") {
    return known(narg - 2, arg + 2);
  } else if (keyword == "path") {
    check = &LJBreakDeck::path;
  } else if (keyword == "writable") {
    check = &LJBreakDeck::writable;
  } else if (keyword == "length") {
    return length(arg[2], narg - 3, arg + 3);
  } else if (keyword == "mkdir") {
    check = &LJBreakDeck::make_folder;
  } else if (keyword == "getenv") {
    if (narg < 4) error->all(FLERR, "Illegal ljbreak/deck command: getenv NAME CHOICE ...");
    return choose(arg[2], narg - 3, arg + 3);
  } else {
    error->all(FLERR, "Illegal ljbreak/deck command: unknown keyword {}", keyword);
  }
  for (int i = first; i < narg; i++) (this->*check)(arg[i]);
}

/* ---------------------------------------------------------------------- */

// every rank tests the same values (rank 0's view of files and folders is broadcast),
// so all ranks refuse together
void LJBreakDeck::refuse(const std::string &message)
{
  error->all(FLERR, label + ": " + message);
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
  // strtod, not utils::numeric: 2025's numeric is std::stod, which throws (uncaught:
  // MPI_Abort) past a double's range; 2021's atof reads 1e-310 as a subnormal and 1e400 as inf
  errno = 0;
  const double x = strtod(value, nullptr);
  const double size = std::fabs(x);
  const bool bad = errno == ERANGE || !std::isfinite(x) || (size != 0 && size < DBL_MIN);
  if (hi > 0 && (bad || (size != 0 && (size < lo || size > hi))))
    refuse(fmt::format("{} = {}: out of range: the deck reads numbers of magnitude {:g} to {:g} "
                       "(or 0); beyond them its formulas underflow or overflow a double",
                       name, value, lo, hi));
  if (bad)
    refuse(fmt::format("{} = {}: out of the range of a double (magnitude {:g} to {:g}, or 0)",
                       name, value, DBL_MIN, DBL_MAX));
}

/* ----------------------------------------------------------------------
   the same text gives the same integer or the same refusal on both builds:
   LAMMPS reads integers with utils::inumeric (digits only; 2021 with atoi,
   which wraps past 2^31, 2025 with an out-of-range error)
------------------------------------------------------------------------- */

void LJBreakDeck::integer(const char *name)
{
  static const std::regex digits("-?[0-9]+");
  const char *value = input->variable->retrieve(name);
  if (!value) return;
  const auto range = fmt::format("an integer from {:.0f} to {:.0f}", lo, hi);
  if (!std::regex_match(value, digits))
    refuse(fmt::format("{} = {}: must be {}, written with digits only", name, value, range));
  errno = 0;
  const long long n = strtoll(value, nullptr, 10);
  if (errno == ERANGE || n < lo || n > hi) refuse(fmt::format("{} = {}: must be {}", name, value, range));
}

/* ---------------------------------------------------------------------- */

// edit distance, for "did you mean"
static size_t distance(const std::string &a, const std::string &b)
{
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); j++) row[j] = j;
  for (size_t i = 1; i <= a.size(); i++) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); j++) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

void LJBreakDeck::known(int n, char **names)
{
  // -var NAME defines NAME before the deck runs; a name the deck never reads would pass
  // silently (a misspelt "gapp" runs the default gap), so every variable defined before
  // the deck's own must be one of its names or declared in EXTRA (names[0])
  std::set<std::string> ok(names, names + n);
  ok.insert("ljbreak_version");
  const char *extra = input->variable->retrieve(names[0]);
  std::istringstream words(extra ? extra : "");
  for (std::string word; words >> word;) ok.insert(word);
  Variable *variable = input->variable;
  for (int i = 0; i < variable->nvar; i++) {
    const std::string name = variable->names[i];
    if (ok.count(name)) continue;
    std::string value = "?";
    if (!variable->equalstyle(i) && !variable->atomstyle(i) && !variable->vectorstyle(i)) {
      const char *text = variable->retrieve(name.c_str());
      if (text) value = text;
    }
    std::string close;
    size_t best = std::max<size_t>(2, name.size() / 3) + 1;
    for (int j = 1; j < n; j++) {
      const size_t d = distance(name, names[j]);
      if (d < best) best = d, close = names[j];
    }
    refuse(fmt::format("{} = {}: not a variable of this deck{}; declare a variable of your own "
                       "with -var {} \"{} ...\" (ljbreak variables lists the deck's)",
                       name, value, close.empty() ? "" : " (did you mean " + close + "?)", names[0],
                       name));
  }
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
   why a folder cannot be made or written ("" if it can), from rank 0's
   view, without creating anything: the deck tests it before any folder or
   file exists (mkdir would otherwise stop half-way, or a dangling link say
   only "Not a directory"; a read-only cache showed only after stage 1)
------------------------------------------------------------------------- */

static std::string long_part(const std::string &path)
{
  if (path.size() > PATH_MAX - 1)
    return fmt::format("{} characters, more than a path may have (PATH_MAX - 1 = {})", path.size(),
                       PATH_MAX - 1);
  size_t start = 0;
  for (auto end = path.find('/'); ; end = path.find('/', start)) {
    const std::string part = path.substr(start, end == std::string::npos ? end : end - start);
    if (part.size() > NAME_MAX)
      return fmt::format("its part {} is {} characters long, more than a file name may have "
                         "(NAME_MAX = {})", part, part.size(), NAME_MAX);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return "";
}

static std::string folder_problem(const std::string &folder)
{
  const std::string why = long_part(folder);
  if (!why.empty()) return why;
  std::string last = folder[0] == '/' ? "/" : ".";
  for (auto end = folder.find('/', 1); ; end = folder.find('/', end + 1)) {
    const std::string part = folder.substr(0, end);
    struct stat st;
    if (lstat(part.c_str(), &st) != 0) {
      if (errno == ENOENT) break;    // this part and the rest are the run's to create
      return fmt::format("cannot look at {}: {}", part, strerror(errno));
    }
    if (S_ISLNK(st.st_mode)) {
      char target[PATH_MAX];
      const ssize_t n = readlink(part.c_str(), target, sizeof(target) - 1);
      target[n > 0 ? n : 0] = '\0';
      if (stat(part.c_str(), &st) != 0)
        return fmt::format("{} is a dangling symbolic link (to {}: {}); remove the link or "
                           "point it at a folder", part, target, strerror(errno));
    }
    if (!S_ISDIR(st.st_mode)) return fmt::format("{} exists and is not a folder", part);
    last = part;
    if (end == std::string::npos) break;
  }
  // W_OK reports a read-only file system (EROFS) also to root, whom no mode bits stop
  if (access(last.c_str(), W_OK | X_OK) != 0)
    return fmt::format("cannot write in {}: {}", last, strerror(errno));
  return "";
}

static std::string bcast(const std::string &text, MPI_Comm world)
{
  std::string out = text;
  int n = out.size();
  MPI_Bcast(&n, 1, MPI_INT, 0, world);
  out.resize(n);
  if (n) MPI_Bcast(&out[0], n, MPI_CHAR, 0, world);
  return out;
}

void LJBreakDeck::writable(const char *name)
{
  const char *value = input->variable->retrieve(name);
  if (!value) return;
  const std::string folder = value;
  const std::string why = bcast(comm->me == 0 ? folder_problem(folder) : "", world);
  if (!why.empty()) refuse(fmt::format("{} = {}: {}", name, folder, why));
}

/* ---------------------------------------------------------------------- */

void LJBreakDeck::length(const char *name, int nfile, char **file)
{
  const char *value = input->variable->retrieve(name);
  if (!value) error->all(FLERR, "Illegal ljbreak/deck command: length: no variable {}", name);
  for (int i = 0; i < nfile; i++) {
    const std::string path = fmt::format("{}/{}", value, file[i]);
    const std::string why = long_part(path);
    if (!why.empty())
      refuse(fmt::format("{} = {}: the run writes {} there: {}", name, value, path, why));
  }
}

/* ----------------------------------------------------------------------
   LAMMPS opens ./log.lammps before it reads the first command (unless
   -log is given); a check that writes nothing closes and removes it, if
   it is still the file this process opened (same inode: not another run's
   log, nor a -log FILE elsewhere; an explicit -log log.lammps looks the
   same) and the screen shows what it held
------------------------------------------------------------------------- */

void LJBreakDeck::drop_log()
{
  if (comm->me != 0 || !lmp->logfile || !lmp->screen || universe->nworlds != 1) return;
  struct stat opened, here;
  if (fstat(fileno(lmp->logfile), &opened) != 0 || stat("log.lammps", &here) != 0) return;
  if (opened.st_dev != here.st_dev || opened.st_ino != here.st_ino) return;
  // what "log none" does (Input::log), then the file goes
  fclose(lmp->logfile);
  lmp->logfile = nullptr;
  universe->ulogfile = nullptr;
  unlink("log.lammps");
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
  if (!value) error->all(FLERR, "Illegal ljbreak/deck command: mkdir: no variable {}", name);
  const std::string folder = value;
  int err = 0, werr = 0;
  if (comm->me == 0) {
    // mkdir -p: each parent in turn (2021's "shell mkdir" creates no parents)
    for (auto end = folder.find('/', 1); !err; end = folder.find('/', end + 1)) {
      const std::string part = folder.substr(0, end);
      if (::mkdir(part.c_str(), 0777) != 0 && errno != EEXIST) err = errno;
      if (end == std::string::npos) break;
    }
    struct stat st;
    if (!err && (stat(folder.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))) err = ENOTDIR;
    // a file can be created in it (root passes access() on a folder it cannot write)
    if (!err) {
      const std::string probe = fmt::format("{}/.ljbreak-probe.{}", folder, getpid());
      const int fd = open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
      if (fd < 0) werr = errno;
      else {
        close(fd);
        unlink(probe.c_str());
      }
    }
  }
  MPI_Bcast(&err, 1, MPI_INT, 0, world);
  MPI_Bcast(&werr, 1, MPI_INT, 0, world);
  if (err)
    refuse(fmt::format("{} = {}: cannot create this folder: {}", name, folder, strerror(err)));
  if (werr)
    refuse(fmt::format("{} = {}: cannot create a file in this folder: {}", name, folder,
                       strerror(werr)));
}
