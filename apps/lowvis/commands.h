// The subcommand table of the lowvis CLI. Each Add*Command registers its
// options on its parent and, when selected, sets `action` to the work to run.
// One file per command family, so that commands are independent.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

namespace lowvis::cli {

// The work of the selected command; returns the exit code.
using Action = std::function<int()>;

// Top-level commands (parent: the app).
void AddLinesCommand(CLI::App& app, Action* action);          // lowvis lines          cmd_lines.cc
void AddVpCommand(CLI::App& app, Action* action);             // lowvis vp             cmd_vp.cc
void AddFeaturesCommand(CLI::App& app, Action* action);       // lowvis features       cmd_features.cc
                                                              // (+ AddBenchFeaturesCommand)
void AddMatchCommand(CLI::App& app, Action* action);          // lowvis match          cmd_match.cc
void AddMakeSequencesCommand(CLI::App& app, Action* action);  // lowvis make-sequences cmd_make_sequences.cc
void AddTrainCommand(CLI::App& app, Action* action);          // lowvis train          cmd_train.cc
void AddPlaceCommand(CLI::App& app, Action* action);          // lowvis place ...      cmd_place.cc
void AddVocabCommand(CLI::App& app, Action* action);          // lowvis vocab train    cmd_vocab.cc
void AddDemoCommand(CLI::App& app, Action* action);           // lowvis demo           cmd_demo.cc
void AddMakeRgbdCommand(CLI::App& app, Action* action);       // lowvis make-rgbd      cmd_make_rgbd.cc
void AddSlamCommand(CLI::App& app, Action* action);           // lowvis slam ...       cmd_slam.cc

// lowvis bench ... (parent: the "bench" subcommand).
void AddBenchLinesCommand(CLI::App& bench, Action* action);     // cmd_bench.cc
void AddBenchFeaturesCommand(CLI::App& bench, Action* action);  // cmd_features.cc
void AddBenchMatchCommand(CLI::App& bench, Action* action);     // cmd_bench_match.cc

// lowvis eval ... (parent: the "eval" subcommand).
void AddEvalLinesCommand(CLI::App& eval, Action* action);     // cmd_eval.cc
void AddEvalVpCommand(CLI::App& eval, Action* action);        // cmd_vp.cc
void AddEvalMatchingCommand(CLI::App& eval, Action* action);  // cmd_eval_matching.cc
void AddEvalPatchesCommand(CLI::App& eval, Action* action);   // cmd_eval_patches.cc

// lowvis slam eval (parent: the "slam" subcommand).
void AddSlamEvalCommand(CLI::App& slam, Action* action);  // cmd_slam_eval.cc

// Sections of `lowvis demo` that live with their commands.
// cmd_vp.cc: ELSED + FSG + uncalibrated VPs of a BGR image, drawn, with a row
// of statistics (segments, lines, VPs, zenith, horizon slope, times).
cv::Mat DemoVanishingPoints(const cv::Mat& image, std::vector<std::string>* row);
// cmd_slam.cc: renders a lap of a room textured with the photographs of
// `samples` into OUT/slam_loop (once), runs the SLAM on it, evaluates it
// and draws OUT/slam_loop_trajectory.png; returns the report section.
std::string DemoSlam(const std::string& samples, const std::string& out, bool force);

}  // namespace lowvis::cli
