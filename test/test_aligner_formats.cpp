// Tests of cpp/include/subt_scoring/aligner_inputs.h: the fiducial ground truth and
// coded-artifacts readers. Input files are written into a fresh temp dir.
#include <gtest/gtest.h>

#include <subt_scoring/aligner_inputs.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <utility>
#include <string>
#include <vector>

using subt_scoring::CodedReport;
using subt_scoring::FiducialSurvey;
using subt_scoring::InputError;

namespace
{

class Formats : public testing::Test
{
protected:
  void SetUp() override
  {
    char tmpl[] = "/tmp/test_aligner_formats.XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }

  void TearDown() override
  {
    for (const std::string& f : files_)
      std::remove(f.c_str());
    rmdir(dir_.c_str());
  }

  std::string write(const std::string& name, const std::string& content)
  {
    const std::string path = dir_ + "/" + name;
    std::ofstream out(path, std::ios::binary);
    out << content;
    files_.push_back(path);
    return path;
  }

  // Expects `read(path)` to throw an InputError naming path:line and every needle.
  template <typename Read>
  void expectError(Read read, const std::string& path, int line, const std::vector<std::string>& needles)
  {
    try
    {
      read(path);
      FAIL() << "no InputError for " << path;
    }
    catch (const InputError& e)
    {
      const std::string what = e.what();
      const std::string where = path + ":" + std::to_string(line) + ": ";
      EXPECT_EQ(what.compare(0, where.size(), where), 0) << "expected to start with '" << where << "': " << what;
      for (const std::string& n : needles)
        EXPECT_NE(what.find(n), std::string::npos) << "expected '" << n << "' in: " << what;
    }
  }

  void expectFiducialError(const std::string& content, int line, const std::vector<std::string>& needles)
  {
    const std::string path = write("bad_" + std::to_string(++count_) + ".txt", content);
    expectError([](const std::string& p) { subt_scoring::readFiducialSurvey(p); }, path, line, needles);
  }

  void expectArtifactError(const std::string& content, int line, const std::vector<std::string>& needles)
  {
    const std::string path = write("bad_" + std::to_string(++count_) + ".artifacts", content);
    expectError([](const std::string& p) { subt_scoring::readCodedArtifacts(p); }, path, line, needles);
  }

  std::string dir_;
  std::vector<std::string> files_;
  int count_ = 0;
};

const std::string kArtifactColumns = "'label time u v image_frame xc yc zc report_frame xb yb zb'";
const std::string kGood = "Backpack 1566248120.5 320 240 cam 0 0 2 base_link 2 0 0.5\n";

}  // namespace

TEST_F(Formats, ReadsFiducialGroundTruth)
{
  const std::string path = write("fiducials.txt",
                                 "# DARPA survey, darpa frame, metres\n"
                                 "\n"
                                 "fiducial_4 0.5821 1.6848 0.501\r\n"
                                 "   \t  \r\n"
                                 "fiducial_0\t-1e-3  +2.5 -0.25   # trailing comment\n"
                                 "fiducial_12 .5 7. 3");  // no final line end
  const FiducialSurvey s = subt_scoring::readFiducialSurvey(path);
  EXPECT_EQ(s.path, path);
  ASSERT_EQ(s.fiducials.size(), 3u);
  EXPECT_EQ(s.fiducials[0].label, "fiducial_4");
  EXPECT_EQ(s.fiducials[0].id, 4);
  EXPECT_EQ(s.fiducials[0].line, 3);
  EXPECT_EQ(s.fiducials[0].position, Eigen::Vector3d(0.5821, 1.6848, 0.501));
  EXPECT_EQ(s.fiducials[1].label, "fiducial_0");
  EXPECT_EQ(s.fiducials[1].id, 0);
  EXPECT_EQ(s.fiducials[1].line, 5);
  EXPECT_EQ(s.fiducials[1].position, Eigen::Vector3d(-0.001, 2.5, -0.25));
  EXPECT_EQ(s.fiducials[2].id, 12);
  EXPECT_EQ(s.fiducials[2].position, Eigen::Vector3d(0.5, 7.0, 3.0));
  ASSERT_NE(s.find("fiducial_12"), nullptr);
  EXPECT_EQ(s.find("fiducial_12")->line, 6);
  EXPECT_EQ(s.find("fiducial_5"), nullptr);
}

TEST_F(Formats, EmptyFiducialFileGivesAnEmptySurvey)
{
  EXPECT_TRUE(subt_scoring::readFiducialSurvey(write("empty.txt", "# nothing\n\n")).fiducials.empty());
}

TEST_F(Formats, ReadsCodedArtifactsWithExactTimes)
{
  const std::string path =
      write("run.artifacts",
            "# label time u v image_frame xc yc zc report_frame xb yb zb\r\n"
            "fiducial_4 1566248117.513248 312.5 200 cam_optical 0.1 -0.2 3.5 base_link 3.5 -0.1 0.2\r\n"
            "\r\n"
            "Backpack 1566248130.000000001 10 20 cam_optical 1 2 3 base_link 4 5 6 # found it\n"
            "fiducial_1 1566248100 0 0 cam_optical 0 0 1 base_link 1 0 0\n"
            "fiducial_4 1566248117.513248 1 1 cam_optical 0 0 2 base_link 2 0 0\n"
            "Survivor 1566248090.999999999 1 1 cam 0 0 2 base_link 2 0 0\n");
  const std::vector<CodedReport> all = subt_scoring::readCodedArtifacts(path);
  ASSERT_EQ(all.size(), 5u);

  const CodedReport& f4 = all[0];
  EXPECT_EQ(f4.label, "fiducial_4");
  EXPECT_TRUE(f4.is_fiducial);
  EXPECT_EQ(f4.fiducial_id, 4);
  EXPECT_EQ(f4.line, 2);
  EXPECT_EQ(f4.time.sec, 1566248117u);
  EXPECT_EQ(f4.time.nsec, 513248000u);
  EXPECT_EQ(f4.u, 312.5);
  EXPECT_EQ(f4.v, 200.0);
  EXPECT_EQ(f4.image_frame, "cam_optical");
  EXPECT_EQ(f4.image_point, Eigen::Vector3d(0.1, -0.2, 3.5));
  EXPECT_EQ(f4.report_frame, "base_link");
  EXPECT_EQ(f4.report_point, Eigen::Vector3d(3.5, -0.1, 0.2));

  EXPECT_EQ(all[1].label, "Backpack");
  EXPECT_FALSE(all[1].is_fiducial);
  EXPECT_EQ(all[1].line, 4);
  EXPECT_EQ(all[1].time.sec, 1566248130u);
  EXPECT_EQ(all[1].time.nsec, 1u);
  EXPECT_EQ(all[1].report_point, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(all[2].time.sec, 1566248100u);
  EXPECT_EQ(all[2].time.nsec, 0u);
  EXPECT_EQ(all[4].time.nsec, 999999999u);

  // Fiducial observations only, by (time, file order).
  const std::vector<CodedReport> obs = subt_scoring::fiducialObservations(all);
  ASSERT_EQ(obs.size(), 3u);
  EXPECT_EQ(obs[0].label, "fiducial_1");
  EXPECT_EQ(obs[1].line, 2);  // same stamp as line 6: file order
  EXPECT_EQ(obs[2].line, 6);
}

TEST_F(Formats, TimesAreExactToTheNanosecond)
{
  // Random stamps written with 9, 6 or 3 decimals read back exactly (a parse through
  // double would be off by a nanosecond for many of them).
  std::mt19937 rng(42);
  std::uniform_int_distribution<uint32_t> sec(1000000000u, 2000000000u), nsec(0u, 999999999u);
  std::ostringstream text;
  std::vector<std::pair<uint32_t, uint32_t>> expected;
  for (int i = 0; i < 5000; ++i)
  {
    const int decimals = 9 - 3 * (i % 3);
    uint32_t ns = nsec(rng);
    for (int k = decimals; k < 9; ++k)
      ns /= 10;
    const uint32_t s = sec(rng);
    text << "fiducial_1 " << s << "." << std::setw(decimals) << std::setfill('0') << ns
         << " 0 0 cam 0 0 1 base 1 0 0\n";
    for (int k = decimals; k < 9; ++k)
      ns *= 10;
    expected.emplace_back(s, ns);
  }
  const std::vector<CodedReport> all = subt_scoring::readCodedArtifacts(write("times.artifacts", text.str()));
  ASSERT_EQ(all.size(), expected.size());
  for (std::size_t i = 0; i < all.size(); ++i)
  {
    ASSERT_EQ(all[i].time.sec, expected[i].first) << "line " << i + 1;
    ASSERT_EQ(all[i].time.nsec, expected[i].second) << "line " << i + 1;
  }
}

TEST_F(Formats, MissingOrUnreadableFiles)
{
  const std::string missing = dir_ + "/no_such.artifacts";
  try
  {
    subt_scoring::readCodedArtifacts(missing);
    FAIL() << "no InputError";
  }
  catch (const InputError& e)
  {
    EXPECT_EQ(std::string(e.what()), missing + ": cannot read coded-artifacts file: No such file or directory");
  }
  try
  {
    subt_scoring::readFiducialSurvey(dir_);
    FAIL() << "no InputError";
  }
  catch (const InputError& e)
  {
    EXPECT_EQ(std::string(e.what()), dir_ + ": cannot read fiducial ground truth file: not a regular file");
  }
  EXPECT_THROW(subt_scoring::readFiducialSurvey(""), InputError);
}

TEST_F(Formats, BadFiducialLines)
{
  const std::string head = "# survey\nfiducial_1 0 0 0\n\n";  // the bad line is line 4
  expectFiducialError(head + "fiducial_2 1 2\n", 4,
                      { "expected 4 columns 'label x y z', got 3: \"fiducial_2 1 2\"" });
  expectFiducialError(head + "fiducial_2 1 2 3 4\r\n", 4, { "got 5", "\"fiducial_2 1 2 3 4\"" });
  expectFiducialError(head + "fiducial_2 1 two 3\n", 4,
                      { "column 3 'y' is not a finite decimal number: 'two'", "'label x y z'",
                        "\"fiducial_2 1 two 3\"" });
  expectFiducialError(head + "fiducial_2 1 nan 3\n", 4, { "'y'", "'nan'" });
  expectFiducialError(head + "fiducial_2 1 2 inf\n", 4, { "'z'", "'inf'" });
  expectFiducialError(head + "fiducial_2 1 2 1e999\n", 4, { "out of range" });
  expectFiducialError(head + "fiducial_2 0x10 2 3\n", 4, { "'x'" });
  expectFiducialError(head + "fiducial_2 1.5.2 2 3\n", 4, { "'x'" });
  expectFiducialError(head + "fiducial_x 1 2 3\n", 4, { "'fiducial_x' is not of the form fiducial_<tag id>" });
  expectFiducialError(head + "fiducial_ 1 2 3\n", 4, { "fiducial_<tag id>" });
  expectFiducialError(head + "fiducial_-2 1 2 3\n", 4, { "fiducial_<tag id>" });
  expectFiducialError(head + "fiducial_02 1 2 3\n", 4, { "fiducial_<tag id>" });
  expectFiducialError(head + "Backpack 1 2 3\n", 4, { "'Backpack'" });
  expectFiducialError(head + "fiducial_1 1 2 3\n", 4, { "duplicate fiducial label 'fiducial_1', first given on line 2" });
}

TEST_F(Formats, BadArtifactLines)
{
  const std::string head = kGood + "# comment\n" + kGood;  // the bad line is line 4
  const std::string eleven = "fiducial_4 1566248117.513248 1 1 cam 0 0 2 base_link 2 0";
  expectArtifactError(head + eleven + "\n", 4,
                      { "expected 12 columns " + kArtifactColumns + ", got 11: \"" + eleven + "\"" });
  expectArtifactError(head + eleven + " 0 0\n", 4, { "got 13" });
  expectArtifactError(head + eleven + " # 0\n", 4, { "got 11" });  // the comment holds no data
  expectArtifactError(head + "fiducial_4 12:30 1 1 cam 0 0 2 base_link 2 0 0\n", 4,
                      { "column 2 'time' is not a time in seconds", "'12:30'", kArtifactColumns });
  expectArtifactError(head + "fiducial_4 -5.0 1 1 cam 0 0 2 base_link 2 0 0\n", 4, { "'time'" });
  expectArtifactError(head + "fiducial_4 1.5e9 1 1 cam 0 0 2 base_link 2 0 0\n", 4, { "'time'" });
  expectArtifactError(head + "fiducial_4 nan 1 1 cam 0 0 2 base_link 2 0 0\n", 4, { "'time'" });
  expectArtifactError(head + "fiducial_4 1.0123456789 1 1 cam 0 0 2 base_link 2 0 0\n", 4,
                      { "more than 9 decimals" });
  expectArtifactError(head + "fiducial_4 4294967296 1 1 cam 0 0 2 base_link 2 0 0\n", 4, { "out of the range" });
  expectArtifactError(head + "fiducial_4 1.5 u 1 cam 0 0 2 base_link 2 0 0\n", 4, { "column 3 'u'" });
  expectArtifactError(head + "fiducial_4 1.5 1 1 cam 0 NaN 2 base_link 2 0 0\n", 4, { "column 7 'yc'", "'NaN'" });
  expectArtifactError(head + "fiducial_4 1.5 1 1 cam 0 0 2 base_link 2 0 -inf\n", 4, { "column 12 'zb'" });
  expectArtifactError(head + "fiducial_four 1.5 1 1 cam 0 0 2 base_link 2 0 0\n", 4,
                      { "'fiducial_four' is not of the form fiducial_<tag id>" });
  // Artifact reports are checked too.
  expectArtifactError(head + "Backpack 1.5 1 1 cam 0 0 2 base_link 2 0 x\n", 4, { "column 12 'zb'" });
  expectArtifactError(head + "Backpack 1.5 1 1 cam 0 0 2 base_link\r\n", 4, { "got 9", "base_link\"" });
  // The line number counts comments, blank lines and CRLF lines.
  expectArtifactError("\r\n# a\r\n\r\n" + kGood + "\n\n" + eleven + "\r\n", 7, { "got 11" });
}

TEST_F(Formats, ErrorMessageFormat)
{
  const std::string path = write("x.artifacts", kGood + kGood + "\n# c\n\n\n" + "Backpack 1 2 3 cam 0 0 0 b 0 0\n");
  try
  {
    subt_scoring::readCodedArtifacts(path);
    FAIL() << "no InputError";
  }
  catch (const InputError& e)
  {
    EXPECT_EQ(std::string(e.what()), path + ":7: expected 12 columns " + kArtifactColumns +
                                         ", got 11: \"Backpack 1 2 3 cam 0 0 0 b 0 0\"");
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
