// The CinemaSink's time_steps layout as a long-running host meets it, under
// mpiexec: steps appended in place, an image directory per thousand images,
// exact file names and times, repeated cycles and times refused on every
// rank, a restart that continues the database, and the permissions a
// database gets from the umask.
#include <gtest/gtest.h>
#include <mpi.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "policies/policy.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/database_directory.hpp"
#include "session/session.hpp"
#include "tasks/time_step_database.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

constexpr int kSize = 12;
const Box kBox{{-1, -1, -1}, {1, 1, 1}};

// This rank's square, in its own slice of the box.
TriangleMesh my_square(const Comm& comm) {
  const float x0 = -1.0f + 2.0f * float(comm.rank()) / float(comm.size());
  const float x1 = x0 + 2.0f / float(comm.size());
  TriangleMesh m;
  m.positions = {x0, -0.5f, 0, x1, -0.5f, 0, x1, 0.5f, 0, x0, 0.5f, 0};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.scalars = {x0, x1, x1, x0};
  return m;
}

StepInput step_at(const TriangleMesh& mesh, std::int64_t cycle, double time, int views = 4) {
  StepInput step;
  step.time = time;
  step.cycle = cycle;
  step.mesh = mesh.view();
  step.bounds = kBox;
  step.views = make_views(CameraSetKind::cinema, views, kBox, kSize, kSize);
  step.width = step.height = kSize;
  return step;
}

// Rank 0's scratch directory for this run, named by its pid (other
// worktrees run this test at the same time on the same /tmp), removed at exit.
struct ScratchRoot {
  ScratchRoot() {
    Comm comm(MPI_COMM_WORLD);
    int pid = ::getpid();
    MPI_Bcast(&pid, 1, MPI_INT, 0, comm.handle());
    dir = fs::temp_directory_path() / ("cinesched_sink_test_" + std::to_string(pid));
    owner = comm.rank() == 0;
    if (owner) fs::create_directories(dir);
    MPI_Barrier(comm.handle());
  }
  ~ScratchRoot() {
    std::error_code ec;
    if (owner) fs::remove_all(dir, ec);
  }
  fs::path dir;
  bool owner = false;
};

// A path every rank agrees on, absent.
fs::path scratch(const Comm& comm, const std::string& name) {
  static const ScratchRoot root;
  const fs::path dir = root.dir / name;
  if (comm.rank() == 0) {
    fs::remove_all(dir);
    fs::remove_all(dir.string() + ".lock");
  }
  MPI_Barrier(comm.handle());
  return dir;
}

Session make_session() {
  return Session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
}

// A host writing one CinemaSink database at `db`: this rank's square, a Session.
struct Host {
  explicit Host(const fs::path& db, CinemaSinkOptions options = {}) : db(db) {
    session.add_sink(std::make_shared<CinemaSink>(db, std::move(options)));
  }
  StepReport render(std::int64_t cycle, double time, int views = 4) {
    return session.render(step_at(mine, cycle, time, views));
  }
  Comm comm{MPI_COMM_WORLD};
  TriangleMesh mine = my_square(comm);
  fs::path db;
  Session session = make_session();
};

// Every file under images/, relative to the database.
std::set<std::string> image_files(const fs::path& db) {
  std::set<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(db / "images")) {
    if (!e.is_directory()) files.insert(fs::relative(e.path(), db).string());
  }
  return files;
}

// Rank 0: data.csv's rows, after checking that every row's file exists and
// that no image file is without a row.
std::vector<std::vector<std::string>> consistent_rows(const fs::path& db) {
  const CinemaTable table = read_cinema_csv(db / "data.csv");  // checks every FILE exists
  EXPECT_EQ(table.columns,
            (std::vector<std::string>{"time", "cycle", "view", "phi", "theta", "FILE"}));
  std::set<std::string> named;
  for (const auto& row : table.rows) {
    EXPECT_TRUE(named.insert(row.back()).second) << "two rows name " << row.back();
  }
  EXPECT_EQ(image_files(db), named) << "image files and data.csv's rows differ";
  return table.rows;
}

std::vector<std::int64_t> cycles_of(const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::int64_t> cycles;
  for (const auto& row : rows) {
    if (cycles.empty() || cycles.back() != std::stoll(row[1])) cycles.push_back(std::stoll(row[1]));
  }
  return cycles;
}

ino_t inode(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st.st_ino;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Expects `fn` to throw the same bad_input Error on every rank, from rank
// 0, whose message holds `words`.
template <typename Fn>
void expect_bad_input(Fn&& fn, const std::string& words) {
  try {
    fn();
    ADD_FAILURE() << "accepted; expected an error saying " << words;
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
    EXPECT_EQ(e.rank(), 0) << e.what();
    EXPECT_NE(e.message().find(words), std::string::npos) << e.message();
  }
}

// A step writes its images beside the earlier ones and publishes them by
// replacing data.csv: the database directory, its image directory and its
// manifest stay those of the first step, and image 1000 on goes to a second
// image directory.
TEST(CinemaSink, StepsAppendInPlaceWithAThousandImagesPerDirectory) {
  Host host(scratch(Comm(MPI_COMM_WORLD), "append"));
  const Comm& comm = host.comm;
  const fs::path& db = host.db;
  constexpr int kViews = 10, kSteps = kImagesPerDirectory / kViews + 1;
  ino_t db_inode = 0, images_inode = 0;
  std::string manifest;
  for (int s = 0; s < kSteps; ++s) {
    host.render(s, 0.25 * s, kViews);
    if (s == 0 && comm.rank() == 0) {
      db_inode = inode(db);
      images_inode = inode(db / "images" / "000000");
      manifest = read_text(db / kDatabaseManifest);
    }
  }
  if (comm.rank() != 0) return;
  EXPECT_EQ(inode(db), db_inode) << "the database was replaced, not appended to";
  EXPECT_EQ(inode(db / "images" / "000000"), images_inode);
  EXPECT_EQ(read_text(db / kDatabaseManifest), manifest) << "the manifest grew";
  const auto rows = consistent_rows(db);
  ASSERT_EQ(rows.size(), std::size_t(kSteps * kViews));
  EXPECT_EQ(rows.front().back(), "images/000000/cycle_000000000000_view_0000.png");
  EXPECT_EQ(rows.back().back(), "images/000001/cycle_000000000100_view_0009.png");
  std::size_t first = 0, second = 0;
  for (const std::string& f : image_files(db)) (f.starts_with("images/000000/") ? first : second)++;
  EXPECT_EQ(first, std::size_t(kImagesPerDirectory));
  EXPECT_EQ(second, std::size_t(kViews));
  EXPECT_EQ(database_replace_problem(db), "");
}

// A step that fails once the database is in place leaves no file of its
// own, and its cycle can be rendered again.
TEST(CinemaSink, AFailedStepLeavesNoFileAndItsCycleMayBeRenderedAgain) {
  Host host(scratch(Comm(MPI_COMM_WORLD), "failed_step"));
  const Comm& comm = host.comm;
  const fs::path& db = host.db;
  const int victim = std::min(comm.size(), 4) - 1;  // owns view `victim` under no-gather
  bool fail = false;
  host.session.add_sink(callback_sink([&](const ImageEvent&) {
    if (fail && comm.rank() == victim) throw std::runtime_error("the host's callback failed");
  }));
  host.render(1, 0.1);
  fail = true;
  EXPECT_THROW(host.render(2, 0.2), Error);
  if (comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(db)), (std::vector<std::int64_t>{1}));
  }
  fail = false;
  host.render(2, 0.2);
  if (comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(db)), (std::vector<std::int64_t>{1, 2}));
  }
}

// Time steps far below data.csv's old six decimals: every step has files of
// its own, and data.csv's time reads back as the very double the host
// passed, always with a decimal point.
class SmallTimeSteps : public testing::TestWithParam<std::pair<double, double>> {};

TEST_P(SmallTimeSteps, KeepEveryImageAndTheExactTime) {
  const auto [start, dt] = GetParam();
  Host host(scratch(Comm(MPI_COMM_WORLD), "dt_" + std::to_string(int(-std::log10(dt)))));
  const fs::path& db = host.db;
  std::vector<double> times;
  for (int s = 0; s < 5; ++s) {
    times.push_back(start + s * dt);
    host.render(s, times.back());
  }
  if (host.comm.rank() != 0) return;
  const auto rows = consistent_rows(db);
  ASSERT_EQ(rows.size(), 5u * 4);
  EXPECT_EQ(image_files(db).size(), 5u * 4);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::string& text = rows[r][0];
    EXPECT_NE(text.find('.'), std::string::npos) << text;
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), times[r / 4]) << text;
  }
}

INSTANTIATE_TEST_SUITE_P(CinemaSink, SmallTimeSteps,
                         testing::Values(std::pair{0.0, 1e-7}, std::pair{1.0, 1e-12},
                                         std::pair{0.0, 1e-12}));

// A step whose time or cycle the database holds is refused on every rank
// as bad input, and nothing is written over.
TEST(CinemaSink, ARepeatedTimeOrCycleIsBadInputOnEveryRank) {
  Host host(scratch(Comm(MPI_COMM_WORLD), "repeated"));
  const fs::path& db = host.db;
  host.render(1, 0.5);
  expect_bad_input([&] { host.render(2, 0.5); }, "time 0.5 is in the database");
  expect_bad_input([&] { host.render(1, 0.75); }, "cycle 1 is in the database");
  expect_bad_input([&] { host.render(3, std::nan("")); }, "must be finite");
  if (host.comm.rank() == 0) {
    const auto rows = consistent_rows(db);
    ASSERT_EQ(rows.size(), 4u);
    EXPECT_EQ(rows[0][0], "0.5");
  }
  host.render(2, 0.75);
  if (host.comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(db)), (std::vector<std::int64_t>{1, 2}));
  }
}

// A simulation restarted from its checkpoint at cycle 3 continues the
// database: cycles 1-2 kept as they were (the same files), 3-5 dropped and
// written again, 6 added; what a killed step left is removed.
TEST(CinemaSink, ARestartKeepsTheCyclesBeforeItAndRewritesTheRest) {
  Comm comm(MPI_COMM_WORLD);
  const fs::path db = scratch(comm, "restart");
  {
    Host host(db);
    for (int c = 1; c <= 5; ++c) host.render(c, 0.1 * c);
  }
  const fs::path first = db / "images/000000/cycle_000000000001_view_0000.png";
  const fs::path third = db / "images/000000/cycle_000000000003_view_0000.png";
  if (comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(db)), (std::vector<std::int64_t>{1, 2, 3, 4, 5}));
    // Marked (inode numbers are reused): a kept file keeps its mark, a
    // rewritten one loses it.
    std::ofstream(first) << "marked";
    std::ofstream(third) << "marked";
    // What a run killed in its step at cycle 7 leaves: an image finished,
    // one half written, data.csv's second name.
    std::ofstream(db / "images/000000/cycle_000000000007_view_0000.png") << "killed";
    std::ofstream(db / "images/000000/.cycle_000000000007_view_0001.partial.png") << "kil";
    fs::create_hard_link(db / "data.csv", db / ".data.csv.swap");
    EXPECT_EQ(database_replace_problem(db), "") << "a killed step's files are ours";
  }
  {
    Host host(db, {.restart_cycle = 3});
    for (int c = 3; c <= 6; ++c) host.render(c, 0.1 * c);
  }
  if (comm.rank() != 0) return;
  const auto rows = consistent_rows(db);  // the killed step's files are gone
  EXPECT_EQ(cycles_of(rows), (std::vector<std::int64_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(rows.size(), 6u * 4);
  EXPECT_EQ(read_text(first), "marked") << "a kept image was written again";
  EXPECT_NE(read_text(third), "marked") << "an image of the restarted cycles was kept";
  EXPECT_FALSE(fs::exists(db / ".data.csv.swap"));
}

// A restart continues only a time_steps database of ours; an absent one
// starts anew; without a restart an old database is replaced whole.
TEST(CinemaSink, ARestartContinuesOnlyATimeStepsDatabaseOfOurs) {
  Comm comm(MPI_COMM_WORLD);
  const CinemaSinkOptions restart{.restart_cycle = 2};
  const fs::path fresh = scratch(comm, "restart_fresh");
  {
    Host host(fresh, restart);
    host.render(2, 0.2);
    host.render(3, 0.3);
  }
  if (comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(fresh)), (std::vector<std::int64_t>{2, 3}));
  }
  Host(fresh).render(7, 0.7);  // no restart: replaced whole
  if (comm.rank() == 0) {
    EXPECT_EQ(cycles_of(consistent_rows(fresh)), (std::vector<std::int64_t>{7}));
  }

  const fs::path one_set = scratch(comm, "restart_one_set");
  Host(one_set, {.layout = CinemaSinkOptions::Layout::one_image_set}).render(1, 0.1);
  const fs::path users = scratch(comm, "restart_users");
  if (comm.rank() == 0) {
    fs::create_directory(users);
    std::ofstream(users / "notes.txt") << "mine";
  }
  for (const auto& [dir, words] : {std::pair{one_set, std::string("one image set")},
                                   std::pair{users, std::string("not a database this program")}}) {
    Host host(dir, restart);
    expect_bad_input([&] { host.render(2, 0.2); }, words);
  }
  if (comm.rank() == 0) {
    EXPECT_TRUE(fs::exists(one_set / "image_0000.png"));
    EXPECT_EQ(read_text(users / "notes.txt"), "mine");
    std::ofstream(fresh / "data.csv", std::ios::app) << "damaged\n";
  }
  {
    // A database that cannot be continued is refused at every step, never
    // replaced by a new one.
    Host host(fresh, restart);
    expect_bad_input([&] { host.render(2, 0.2); }, "line 6 (damaged)");
    expect_bad_input([&] { host.render(3, 0.3); }, "line 6 (damaged)");
  }
  if (comm.rank() == 0) {
    EXPECT_NE(read_text(fresh / "data.csv").find("damaged"), std::string::npos);
  }
}

// Ranks that do not see one directory at the output path (node-local
// storage; here /proc/self/cwd, which each rank resolves in a directory of
// its own) are refused before anything renders, as bad input on every
// rank that names the path: whether the directory is missing on the other
// ranks (a new database) or is another one there (a database continued).
TEST(CinemaSink, AnOutputRanksDoNotShareIsRefusedBeforeRendering) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_square(comm);
  const fs::path base = scratch(comm, "not_shared");
  const fs::path own = base / ("rank" + std::to_string(comm.rank()));
  fs::create_directories(own / "continued.cdb" / "images" / "000000");
  if (comm.rank() == 0) {  // a database to continue, in rank 0's directory only
    fs::remove_all(own / "continued.cdb");
    OutputLock lock(own / "continued.cdb");
    StagedDatabase staged(own / "continued.cdb");
    TimeStepDatabase::create(staged.dir());
    staged.seal(SealedLayout::time_steps);
  }
  MPI_Barrier(comm.handle());
  const fs::path before = fs::current_path();
  fs::current_path(own);
  for (const auto& [name, options] :
       {std::pair{std::string("new.cdb"), CinemaSinkOptions{}},
        std::pair{std::string("continued.cdb"), CinemaSinkOptions{.restart_cycle = 0}}}) {
    const fs::path db = "/proc/self/cwd/" + name;
    Session session = make_session();
    session.add_sink(std::make_shared<CinemaSink>(db, options));
    int delivered = 0;
    session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
    try {
      session.render(step_at(mine, 1, 0.1));
      EXPECT_EQ(comm.size(), 1) << "ranks that see different directories at " << db;
    } catch (const Error& e) {
      EXPECT_GT(comm.size(), 1) << e.what();
      EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
      EXPECT_NE(e.message().find("'" + db.string()), std::string::npos) << e.message();
      EXPECT_NE(e.message().find("a file system all ranks see"), std::string::npos) << e.message();
      EXPECT_EQ(delivered, 0) << "images were rendered before the check";
      if (comm.rank() == 0 && options.restart_cycle) {
        EXPECT_TRUE(fs::is_empty(own / name / "images" / "000000")) << "a probe was left";
      }
    }
  }
  fs::current_path(before);
}

// The sealed database is readable as the umask allows, like any directory
// the host makes (a staging directory is made by mkdir, not mkdtemp's 0700).
class Umask : public testing::TestWithParam<mode_t> {};

TEST_P(Umask, DecidesTheDatabasesPermissions) {
  Comm comm(MPI_COMM_WORLD);
  const mode_t mask = GetParam();
  const mode_t before = ::umask(mask);
  auto mode = [](const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
  };
  for (const auto layout :
       {CinemaSinkOptions::Layout::time_steps, CinemaSinkOptions::Layout::one_image_set}) {
    const bool steps = layout == CinemaSinkOptions::Layout::time_steps;
    const fs::path db =
        scratch(comm, "umask_" + std::to_string(mask) + (steps ? "_steps" : "_one_set"));
    {
      Host host(db, {.layout = layout});
      host.render(1, 0.1);
      host.render(2, 0.2);
    }
    if (comm.rank() != 0) continue;
    EXPECT_EQ(mode(db), 0777 & ~mask) << db;
    EXPECT_EQ(mode(db / "data.csv"), 0666 & ~mask);
    if (steps) {
      EXPECT_EQ(mode(db / "images"), 0777 & ~mask);
      EXPECT_EQ(mode(db / "images/000000"), 0777 & ~mask);
    }
  }
  ::umask(before);
}

INSTANTIATE_TEST_SUITE_P(CinemaSink, Umask, testing::Values(mode_t(022), mode_t(077)));

}  // namespace
}  // namespace cinesched
