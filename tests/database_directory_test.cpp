// The output path's promises without MPI: only our databases are replaced,
// replacement is atomic, every state a kill can leave is recovered, one run
// per output at a time.
#include "tasks/database_directory.hpp"

#include "tasks/time_step_database.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

namespace cinesched {
namespace {
namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

class DatabaseDirectory : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "cinesched-dbdir-XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    root_ = pattern;
    target_ = root_ / "db.cdb";
  }
  void TearDown() override { fs::remove_all(root_); }

  // A sealed database at target_ holding one image file with `content`.
  void make_database(const std::string& content) {
    OutputLock lock(target_);
    StagedDatabase staged(target_);
    write(staged.dir() / "image_0000.png", content);
    write(staged.dir() / "data.csv", "image,FILE\n0,image_0000.png\n");
    staged.seal();
  }

  fs::path root_, target_;
};

TEST_F(DatabaseDirectory, ReplacesOnlyWhatThisProgramWrote) {
  EXPECT_EQ(database_replace_problem(target_), "");  // absent
  fs::create_directory(target_);
  EXPECT_EQ(database_replace_problem(target_), "");  // empty
  write(target_ / "run.json", "{}");                 // a user's folder with a run.json
  EXPECT_NE(database_replace_problem(target_).find("not a database this program wrote"),
            std::string::npos);
  fs::remove_all(target_);
  make_database("a");
  EXPECT_EQ(database_replace_problem(target_), "");
  write(target_ / "notes.txt", "mine");
  EXPECT_NE(database_replace_problem(target_).find("'notes.txt', which its manifest does not list"),
            std::string::npos);
  fs::remove(target_ / "notes.txt");
  fs::remove(target_ / "image_0000.png");
  EXPECT_NE(database_replace_problem(target_).find("'image_0000.png', which is missing"),
            std::string::npos);
  fs::remove_all(target_);
  fs::create_directory_symlink(root_, target_);
  EXPECT_NE(database_replace_problem(target_).find("symbolic link"), std::string::npos);
}

// Found while writing the database_manifest fuzz target: a manifest field of another
// type made nlohmann's value() throw out of the check, and `render --out` end
// with exit 3 instead of refusing the directory with exit 2.
TEST_F(DatabaseDirectory, AManifestOfTheWrongShapeIsRefusedNeverThrown) {
  // The same check decides which staging-named directories beside --out a
  // killed run left (recover_interrupted): one with a damaged manifest is
  // not ours, and stays.
  const fs::path staging = root_ / "db.cdb.partial-1-XXXXXX";
  for (const fs::path& dir : {target_, staging}) {
    fs::create_directory(dir);
    write(dir / "data.csv", "FILE\n");
  }
  for (const char* manifest :
       {R"({"program": 1, "format": 1, "files": ["data.csv"]})",
        R"({"program": "cinesched", "format": "1", "files": ["data.csv"]})",
        R"({"program": "cinesched", "format": 1.0, "files": ["data.csv"]})",
        R"({"program": "cinesched", "format": 1, "files": "data.csv"})",
        R"({"program": "cinesched", "format": 1, "files": [1]})", R"(["cinesched", 1])", "{"}) {
    write(target_ / kDatabaseManifest, manifest);
    write(staging / kDatabaseManifest, manifest);
    std::string why;
    EXPECT_NO_THROW(why = database_replace_problem(target_)) << manifest;
    EXPECT_NE(why.find("not a database this program wrote"), std::string::npos) << manifest;
    EXPECT_NO_THROW(recover_interrupted(target_)) << manifest;
    EXPECT_TRUE(fs::exists(staging / "data.csv")) << manifest;
  }
  write(target_ / kDatabaseManifest,
        R"({"program": "cinesched", "format": 1, "files": ["data.csv"]})");
  // The damaged staging-named directory beside it is not ours: in the way.
  EXPECT_NE(database_replace_problem(target_).find("db.cdb.partial-1-XXXXXX' is in the way"),
            std::string::npos);
  fs::remove_all(staging);
  EXPECT_EQ(database_replace_problem(target_), "");
}

// A time_steps database lists no files (its manifest would grow every
// step): it is ours when everything in it has a name of its layout.
TEST_F(DatabaseDirectory, ATimeStepsDatabaseIsOursOnlyWithTheNamesOfItsLayout) {
  {
    OutputLock lock(target_);
    StagedDatabase staged(target_);
    TimeStepDatabase db = TimeStepDatabase::create(staged.dir());
    const fs::path images = db.begin_step(12, 0.5);
    write(images / time_step_image_name(12, 0, ImageType::static_color), "px");
    db.commit_step({View{}}, ImageType::static_color);
    staged.seal(SealedLayout::time_steps);
  }
  EXPECT_EQ(database_replace_problem(target_), "");
  EXPECT_EQ(sealed_layout(target_), SealedLayout::time_steps);
  EXPECT_EQ(read(target_ / "data.csv"),
            "time,cycle,view,phi,theta,FILE\n"
            "0.5,12,0,0.000000,0.000000,images/000000/cycle_000000000012_view_0000.png\n");
  const fs::path image_dir = target_ / "images" / "000000";
  const std::pair<fs::path, std::string> foreign[] = {
      {target_ / "notes.txt", "'notes.txt'"},
      {image_dir / "mine.png", "'images/000000/mine.png'"},
      {target_ / "images" / "old", "'images/old'"}};
  for (const auto& [path, named] : foreign) {
    write(path, "mine");
    const std::string why = database_replace_problem(target_);
    EXPECT_NE(why.find("not a database this program wrote"), std::string::npos) << why;
    EXPECT_NE(why.find(named), std::string::npos) << why;
    fs::remove(path);
  }
  fs::create_symlink(root_, image_dir / "cycle_000000000013_view_0000.png");
  EXPECT_NE(database_replace_problem(target_), "");
  fs::remove(image_dir / "cycle_000000000013_view_0000.png");
  fs::remove(target_ / "data.csv");
  EXPECT_NE(database_replace_problem(target_).find("data.csv is missing"), std::string::npos);
  write(target_ / "data.csv", "");
  write(target_ / kDatabaseManifest, R"({"program": "cinesched", "format": 2, "layout": "x"})");
  EXPECT_NE(database_replace_problem(target_).find("not a cinesched manifest"), std::string::npos);
}

// Spec D readers type a column from its text: every time has a decimal
// point, and reads back as the same double.
TEST(TimeStepDatabase, TimesKeepEveryDigitAndADecimalPoint) {
  for (const double t : {0.0, 1.0, -3.0, 0.1, 1e-7, 1e-12, 1.0 + 1e-12, 1e16, 1.0 / 3.0, 1e300}) {
    const std::string text = csv_time(t);
    EXPECT_NE(text.find('.'), std::string::npos) << text;
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), t) << text;
  }
  EXPECT_EQ(csv_time(2.0), "2.0");
  EXPECT_EQ(csv_time(1e-7), "1.0e-07");
}

TEST_F(DatabaseDirectory, SealReplacesTheOldDatabaseAndLeavesNothingBeside) {
  make_database("old");
  make_database("new");
  EXPECT_EQ(read(target_ / "image_0000.png"), "new");
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});  // no staging, no lock file
  EXPECT_EQ(names_in(target_),
            (std::set<std::string>{kDatabaseManifest, "data.csv", "image_0000.png"}));
}

TEST_F(DatabaseDirectory, AnUnsealedStagingDirectoryIsRemovedAndTheOldDatabaseKept) {
  make_database("old");
  {
    OutputLock lock(target_);
    StagedDatabase staged(target_);
    EXPECT_TRUE(staged.dir().filename().string().starts_with("db.cdb.partial-" +
                                                             std::to_string(getpid()) + "-"));
    write(staged.dir() / "image_0000.png", "half");
  }  // a failed run: never sealed
  EXPECT_EQ(read(target_ / "image_0000.png"), "old");
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});
}

TEST_F(DatabaseDirectory, RecoveryRemovesAKilledRunsStagingAndKeepsTheDatabase) {
  make_database("old");
  const fs::path staging = root_ / "db.cdb.partial-99999-abcdef";  // killed mid-run
  fs::create_directory(staging);
  write(staging / kStagingMarker, "cinesched 99999\n");
  write(staging / "image_0000.png", "half");
  const fs::path empty = root_ / "db.cdb.partial-99999-ghijkl";  // killed right after mkdtemp
  fs::create_directory(empty);
  const fs::path users = root_ / "db.cdb.partial-mine";  // not ours: no marker
  fs::create_directory(users);
  write(users / "thesis.tex", "keep me");
  const fs::path exchanged = root_ / "db.cdb.partial-99999-mnopqr";  // old one after the swap
  fs::copy(target_, exchanged);
  OutputLock lock(target_);
  EXPECT_EQ(recover_interrupted(target_).size(), 3u);
  EXPECT_EQ(read(target_ / "image_0000.png"), "old");
  EXPECT_EQ(read(users / "thesis.tex"), "keep me");
  EXPECT_EQ(names_in(root_),
            (std::set<std::string>{"db.cdb", "db.cdb.lock", "db.cdb.partial-mine"}));
}

TEST_F(DatabaseDirectory, AResumedRunTakesOverTheStagingOfItsJobOnly) {
  const std::string job = R"({"images":4,"workload":"balanced"})";
  // Two runs killed mid-way: one of this job with two images, one of another job.
  auto killed = [&](const std::string& name, const std::string& recorded, int images) {
    const fs::path dir = root_ / ("db.cdb.partial-99999-" + name);
    fs::create_directory(dir);
    write(dir / kStagingMarker, "cinesched 99999\n");
    write(dir / kStagingJob, recorded);
    for (int i = 0; i < images; ++i) write(dir / ("image_000" + std::to_string(i) + ".png"), "px");
    write(dir / ".image_0002.partial.png", "hal");  // a write the kill cut short
    return dir;
  };
  const fs::path ours = killed("aaaaaa", R"({"workload":"balanced","images":4})", 2);
  killed("bbbbbb", R"({"images":5,"workload":"balanced"})", 3);
  OutputLock lock(target_);
  EXPECT_EQ(find_interrupted(target_, job), ours);  // the same JSON object, keys in any order
  EXPECT_EQ(recover_interrupted(target_, ours).size(), 1u);  // the other job's goes
  fs::path after_failure;
  {
    StagedDatabase staged(target_, job, ours);
    EXPECT_FALSE(fs::exists(ours));
    EXPECT_EQ(names_in(staged.dir()), (std::set<std::string>{kStagingMarker, kStagingJob,
                                                             "image_0000.png", "image_0001.png"}));
    // Not sealed (the run failed): the images it took over stay for the next --resume.
    after_failure = staged.dir();
  }
  ASSERT_TRUE(fs::exists(after_failure / "image_0001.png"));
  EXPECT_EQ(find_interrupted(target_, job), after_failure);
  {
    StagedDatabase staged(target_, job, after_failure);
    write(staged.dir() / "image_0002.png", "px");
    staged.seal();
  }
  EXPECT_EQ(nlohmann::json::parse(sealed_job(target_)), nlohmann::json::parse(job));
  EXPECT_EQ(names_in(target_), (std::set<std::string>{kDatabaseManifest, "image_0000.png",
                                                      "image_0001.png", "image_0002.png"}));
  EXPECT_EQ(find_interrupted(target_, job), fs::path());
}

TEST_F(DatabaseDirectory, RecoveryPutsBackTheNewestCompleteDatabaseAKillLeftOutside) {
  // Without RENAME_EXCHANGE: old aside, then new in. Killed between the two.
  make_database("old");
  const fs::path staging = root_ / "db.cdb.partial-99999-abcdef";
  fs::rename(target_, fs::path(staging.string() + ".old"));
  make_database("new");
  fs::rename(target_, staging);  // sealed, not yet moved in
  {
    OutputLock lock(target_);
    recover_interrupted(target_);
  }
  EXPECT_EQ(read(target_ / "image_0000.png"), "new");
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});

  // Killed after moving the old one aside, before sealing the new: the old returns.
  fs::rename(target_, fs::path(staging.string() + ".old"));
  {
    OutputLock lock(target_);
    recover_interrupted(target_);
  }
  EXPECT_EQ(read(target_ / "image_0000.png"), "new");
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});
}

TEST_F(DatabaseDirectory, OneRunPerOutputAcrossProcesses) {
  OutputLock held(target_);
  OutputLock again(target_);  // the same process: shared, not refused
  pid_t child = fork();
  if (child == 0) {
    int code = 0;
    try {
      OutputLock theirs(target_);
    } catch (const OutputBusy&) {
      code = 7;
    } catch (...) {
      code = 8;
    }
    _exit(code);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 7);
  const pid_t me = getpid();
  child = fork();
  if (child == 0) {
    try {
      OutputLock theirs(target_);
    } catch (const OutputBusy& e) {
      const bool names_holder =
          std::string(e.what()).find("cinesched " + std::to_string(me)) != std::string::npos;
      _exit(names_holder ? 0 : 9);
    }
    _exit(10);
  }
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the message names the holder's pid";
}

TEST_F(DatabaseDirectory, ALockFileOfAnotherProgramIsNeitherUsedNorRemoved) {
  write(root_ / "db.cdb.lock", "someone else's\n");
  EXPECT_THROW(OutputLock lock(target_), std::runtime_error);
  EXPECT_EQ(read(root_ / "db.cdb.lock"), "someone else's\n");
  write(root_ / "db.cdb.lock", "cinesched 99999\n");  // left by a killed run of ours
  { OutputLock lock(target_); }
  EXPECT_FALSE(fs::exists(root_ / "db.cdb.lock"));
}

TEST_F(DatabaseDirectory, OwnedFilesAreOverwrittenOnlyIfOurs) {
  const fs::path csv = root_ / "speedup.csv";
  EXPECT_EQ(owned_file_problem(csv), "");
  write(csv, "the user's");
  EXPECT_NE(owned_file_problem(csv).find("not written by cinesched"), std::string::npos);
  fs::remove(csv);
  write_owned_file(csv, "ours 1");
  EXPECT_EQ(owned_file_problem(csv), "");
  write_owned_file(csv, "ours 2");
  EXPECT_EQ(read(csv), "ours 2");
}

// A database of policies (render --policy all): sealed databases and files,
// all listed; a different kind from one image set, and never replaced by it
// nor replacing it.
TEST_F(DatabaseDirectory, APoliciesDatabaseAndOneImageSetNeverReplaceEachOther) {
  auto make_policies = [&](const fs::path& target) {
    OutputLock lock(target);
    StagedDatabase staged(target, R"({"images": 2})");
    for (const char* name : {"traditional.cdb", "no-gather.cdb"}) {
      const fs::path db = staged.dir() / name;
      OutputLock inner(db);
      StagedDatabase sub(db);
      write(sub.dir() / "data.csv", "image,FILE\n");
      sub.seal();
    }
    write(staged.dir() / "speedup.csv", "policy\n");
    staged.seal(SealedLayout::policies);
  };
  make_policies(target_);
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});
  EXPECT_EQ(names_in(target_), (std::set<std::string>{kDatabaseManifest, "traditional.cdb",
                                                      "no-gather.cdb", "speedup.csv"}));
  EXPECT_EQ(sealed_layout(target_), SealedLayout::policies);
  EXPECT_EQ(sealed_job(target_), R"({"images":2})");
  EXPECT_EQ(database_replace_problem(target_, SealedLayout::policies), "");
  make_policies(target_);  // replaced whole, nothing left beside
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});
  for (SealedLayout other : {SealedLayout::listed_files, SealedLayout::time_steps}) {
    const std::string why = database_replace_problem(target_, other);
    EXPECT_NE(why.find("is a directory of one database per policy"), std::string::npos) << why;
  }
  // Anything unlisted, or a database in it that is not whole, makes it not ours.
  write(target_ / "notes.txt", "mine");
  EXPECT_NE(database_replace_problem(target_, SealedLayout::policies)
                .find("'notes.txt', which its manifest does not list"),
            std::string::npos);
  fs::remove(target_ / "notes.txt");
  write(target_ / "traditional.cdb" / "notes.txt", "mine");
  EXPECT_NE(database_replace_problem(target_, SealedLayout::policies)
                .find("its database 'traditional.cdb' is not whole"),
            std::string::npos);
  fs::remove(target_ / "traditional.cdb" / "notes.txt");
  fs::remove(target_ / "speedup.csv");
  EXPECT_NE(database_replace_problem(target_, SealedLayout::policies)
                .find("lists 'speedup.csv', which is missing"),
            std::string::npos);
  fs::remove_all(target_);
  make_database("one image set");
  const std::string why = database_replace_problem(target_, SealedLayout::policies);
  EXPECT_NE(why.find("is a database of one image set"), std::string::npos) << why;
  EXPECT_EQ(database_replace_problem(target_, SealedLayout::time_steps), "");
  // A directory an older cinesched wrote with --policy all (sealed databases
  // and the files .cinesched-files lists) is replaced by the new kind.
  fs::remove_all(target_);
  fs::create_directory(target_);
  make_database("a");
  fs::rename(target_, root_ / "traditional.cdb");
  fs::create_directory(target_);
  fs::rename(root_ / "traditional.cdb", target_ / "traditional.cdb");
  write_owned_file(target_ / "speedup.csv", "policy\n");
  EXPECT_EQ(database_replace_problem(target_, SealedLayout::policies), "");
  EXPECT_NE(database_replace_problem(target_), "");
  write(target_ / "notes.txt", "mine");
  EXPECT_NE(database_replace_problem(target_, SealedLayout::policies), "");
}

// Our staging directories are `<out>.partial-<pid>-XXXXXX`; anything else
// of a name near them is the user's: refused up front, and never removed.
TEST_F(DatabaseDirectory, AUsersPartialBesideTheOutputIsRefusedAndKept) {
  make_database("old");
  const fs::path users = root_ / "db.cdb.partial";
  fs::create_directory(users);
  write(users / "thesis.tex", "keep me");
  std::string why = database_replace_problem(target_);
  EXPECT_NE(why.find("db.cdb.partial' is in the way"), std::string::npos) << why;
  const fs::path empty = root_ / "db.cdb.partial-mine";  // empty, but not named as ours
  fs::create_directory(empty);
  fs::remove_all(users);
  why = database_replace_problem(target_);
  EXPECT_NE(why.find("db.cdb.partial-mine' is in the way"), std::string::npos) << why;
  {
    OutputLock lock(target_);
    EXPECT_TRUE(recover_interrupted(target_).empty());
  }
  EXPECT_TRUE(fs::is_directory(empty));
  fs::remove(empty);
  write(root_ / "db.cdb.partially.txt", "another name");  // not in our namespace
  EXPECT_EQ(database_replace_problem(target_), "");
}

// A full disk while the staging directory or the lock is being made: the
// writes fail (here: a file size limit of 0 bytes, EFBIG as ENOSPC would),
// the error says so, and nothing is left beside the output.
TEST_F(DatabaseDirectory, StagingThatCannotBeWrittenLeavesNothing) {
  make_database("old");
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit none = saved;
  none.rlim_cur = 0;
  std::string lock_error, staging_error;
  {
    std::optional<OutputLock> lock;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &none), 0);
    try {
      OutputLock refused(target_);
    } catch (const std::runtime_error& e) {
      lock_error = e.what();
    }
    setrlimit(RLIMIT_FSIZE, &saved);
    EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"}) << "the lock file stays";
    lock.emplace(target_);
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &none), 0);
    for (const std::string job : {"", R"({"images": 1})"}) {
      try {
        StagedDatabase staged(target_, job);
        ADD_FAILURE() << "staged with no room";
      } catch (const std::runtime_error& e) {
        staging_error = e.what();
      }
      EXPECT_EQ(names_in(root_), (std::set<std::string>{"db.cdb", "db.cdb.lock"}));
    }
    setrlimit(RLIMIT_FSIZE, &saved);
  }
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(lock_error.find("cannot write the lock file"), std::string::npos) << lock_error;
  EXPECT_NE(staging_error.find("cannot write"), std::string::npos) << staging_error;
  EXPECT_NE(staging_error.find(kStagingMarker), std::string::npos) << staging_error;
  EXPECT_EQ(names_in(root_), std::set<std::string>{"db.cdb"});
  EXPECT_EQ(read(target_ / "image_0000.png"), "old");
}

TEST(PathWithin, ComparesNormalisedPaths) {
  EXPECT_TRUE(path_within("/a/b/c.json", "/a/b"));
  EXPECT_TRUE(path_within("/a/b", "/a/b/"));
  EXPECT_TRUE(path_within("/a/x/../b/c", "/a/b"));
  EXPECT_FALSE(path_within("/a/bc/d", "/a/b"));
  EXPECT_FALSE(path_within("/a", "/a/b"));
}

}  // namespace
}  // namespace cinesched
