// The bad-input corpus across the whole CLI (bad_input_test.cpp covers the take readers): every
// subcommand fed broken files and arguments exits with code 2 and one error line on stderr that
// names the file (or the argument) and the problem, within a time limit, with no crash and no
// output file left behind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "test_util.h"

namespace rigcast {
namespace {

namespace fs = std::filesystem;
using test::slurp;

struct RunResult {
  int exit_code = -1;
  std::string err;
};

RunResult rigcast(const std::string& args, const std::string& dir) {
  const std::string err = dir + "/stderr.txt";
  const std::string cmd = "cd '" + dir + "' && timeout 30 '" + std::string(RIGCAST_EXE) + "' " +
                          args + " >/dev/null 2>'" + err + "' </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.err = slurp(err);
  fs::remove(err);
  return r;
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

std::string src(const std::string& rel) { return std::string(RIGCAST_SOURCE_DIR) + "/" + rel; }

std::set<std::string> listing(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    out.insert(fs::relative(e.path(), dir).string());
  return out;
}

// Valid inputs every case starts from, made once with rigcast itself.
class BadCommands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    const std::string d = dir_->path();
    auto ok = [&](const std::string& args) {
      const RunResult r = rigcast(args, d);
      ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    };
    // 40 frames around the bundled map's neutral frame, which becomes frame 12 of the cut.
    auto map = nlohmann::json::parse(slurp(src("samples/characters/rocketbox_male_08.map.json")));
    const int neutral = map["neutral"]["frame"].get<int>(), first = std::max(0, neutral - 12);
    ok("convert '" + src("samples/animface_cheeks.c3d") + "' take.c3d --frames " +
       std::to_string(first) + ":" + std::to_string(first + 40));
    ok("pca fit --speaker a=take.c3d --out basis.json");
    ok("pca project --basis basis.json --markers take.c3d --k 6 --speaker a --out p.f32");
    ok("convert take.c3d take.trc");
    ok("pca fit --speaker b=take.c3d --drop 'Chin.*' --out other_basis.json");
    map["neutral"]["take"] = d + "/take.c3d";
    map["neutral"]["frame"] = neutral - first;
    write(d + "/map.json", map.dump(1));
    fs::copy_file(src("samples/characters/rocketbox_male_08.glb"), d + "/char.glb");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static test::TempDir* dir_;
};
test::TempDir* BadCommands::dir_ = nullptr;

struct Case {
  std::string name;
  // Writes the case's broken inputs into `dir` (which holds copies of the valid ones).
  std::function<void(const std::string& dir)> setup;
  std::string args;    // run in the case's folder
  std::string expect;  // the error line must contain this (the file, field or argument)
};

std::string edited_json(const std::string& path, const std::function<void(nlohmann::json&)>& f) {
  auto j = nlohmann::json::parse(slurp(path));
  f(j);
  return j.dump(1);
}

std::vector<Case> cases() {
  auto none = [](const std::string&) {};
  std::string exact_x, exact_y;  // 2001 pairs: more than --mode exact accepts
  for (int i = 0; i < 2001; ++i) {
    exact_x += (i ? "," : "") + std::to_string(i % 7);
    exact_y += (i ? "," : "") + std::to_string(i % 5 + 10);
  }
  auto file = [](const std::string& name, const std::string& text) {
    return [=](const std::string& d) { write(d + "/" + name, text); };
  };
  auto basis_edit = [](std::function<void(nlohmann::json&)> f) {
    return [=](const std::string& d) { write(d + "/bad.json", edited_json(d + "/basis.json", f)); };
  };
  auto map_edit = [](std::function<void(nlohmann::json&)> f) {
    return
        [=](const std::string& d) { write(d + "/bad.map.json", edited_json(d + "/map.json", f)); };
  };
  auto sidecar_edit = [](std::function<void(nlohmann::json&)> f) {
    return [=](const std::string& d) {
      fs::copy_file(d + "/p.f32", d + "/q.f32");
      write(d + "/q.f32.json", edited_json(d + "/p.f32.json", f));
    };
  };
  // Inline neutral positions, marker i at x = 10 i mm, except marker 1 at x = `second`.
  auto inline_neutral = [&](double second) {
    return map_edit([second](auto& j) {
      nlohmann::json pos = nlohmann::json::object();
      for (size_t i = 0; i < j["markers"].size(); ++i)
        pos[j["markers"][i]["name"].template get<std::string>()] = {10.0 * i, 0.0, 0.0};
      pos[j["markers"][1]["name"].template get<std::string>()] = {second, 0.0, 0.0};
      j["neutral"] = {{"positions", pos}};
      j.erase("stabilize");
    });
  };
  const std::string rt = "retarget --character char.glb --map map.json ";
  const std::string proj = "pca project --basis bad.json --markers take.c3d --out o.f32";
  const std::string rec =
      "pca reconstruct --basis basis.json --speaker a --params q.f32 --out o.c3d";
  return {
      // pca fit
      {"fit_speaker_without_name", none, "pca fit --speaker take.c3d --out o.json", "--speaker"},
      {"fit_missing_take", none, "pca fit --speaker a=nope.c3d --out o.json", "nope.c3d"},
      {"fit_garbage_take", file("g.c3d", "not a take at all\n"),
       "pca fit --speaker a=g.c3d --out o.json", "g.c3d"},
      {"fit_two_stable_markers", none,
       "pca fit --speaker a=take.c3d --stabilize Chin,NoseHead --out o.json", "stable markers"},
      {"fit_unknown_stable_marker", none,
       "pca fit --speaker a=take.c3d --stabilize Chin,NoseHead,Nope --out o.json", "Nope"},
      {"fit_bad_regex", none, "pca fit --speaker a=take.c3d --drop '(' --out o.json", "--drop"},
      {"fit_out_is_input", none, "pca fit --speaker a=take.c3d --out take.c3d", "take.c3d"},
      // pca project: broken basis files
      {"basis_not_json", file("bad.json", "{\"format\": "), proj, "bad.json"},
      {"basis_wrong_format", basis_edit([](auto& j) { j["format"] = "other"; }), proj, "format"},
      {"basis_wrong_version", basis_edit([](auto& j) { j["version"] = 7; }), proj, "version"},
      {"basis_short_u_column", basis_edit([](auto& j) { j["u_columns"][2].erase(0); }), proj,
       "u_columns[2]"},
      {"basis_string_eigenvalue", basis_edit([](auto& j) { j["eigenvalues"][0] = "big"; }), proj,
       "eigenvalues"},
      {"basis_missing_means", basis_edit([](auto& j) { j.erase("means"); }), proj, "means"},
      {"basis_marker_count", basis_edit([](auto& j) { j["markers"].erase(0); }), proj, "bad.json"},
      {"basis_not_orthonormal", basis_edit([](auto& j) { j["u_columns"][0][0] = 5.0; }), proj,
       "bad.json"},
      {"project_k_too_big", none,
       "pca project --basis basis.json --markers take.c3d --k 100000 --out o.f32", "--k"},
      {"project_unknown_speaker", none,
       "pca project --basis basis.json --markers take.c3d --speaker zz --out o.f32", "zz"},
      {"project_take_without_markers",
       [](const std::string& d) {
         write(d + "/other.csv", "frame,time,q_x,q_y,q_z\n1,0,1,2,3\n2,0.01,1,2,3\n");
       },
       "pca project --basis basis.json --markers other.csv --out o.f32", "other.csv"},
      {"project_out_is_basis", none,
       "pca project --basis basis.json --markers take.c3d --out basis.json", "basis.json"},
      // pca reconstruct: broken parameter files and sidecars
      {"params_missing", none,
       "pca reconstruct --basis basis.json --speaker a --params nope.f32 --out o.c3d", "nope.f32"},
      {"params_partial_frame",
       [](const std::string& d) {
         fs::copy_file(d + "/p.f32.json", d + "/q.f32.json");
         write(d + "/q.f32", slurp(d + "/p.f32").substr(0, 30));
       },
       rec, "q.f32"},
      {"params_nan",
       [](const std::string& d) {
         fs::copy_file(d + "/p.f32.json", d + "/q.f32.json");
         std::string b = slurp(d + "/p.f32");
         const uint32_t nan = 0x7fc00000;
         std::memcpy(&b[8], &nan, 4);
         write(d + "/q.f32", b);
       },
       rec, "q.f32"},
      {"sidecar_not_json",
       [](const std::string& d) {
         fs::copy_file(d + "/p.f32", d + "/q.f32");
         write(d + "/q.f32.json", "{{{");
       },
       rec, "q.f32.json"},
      {"sidecar_wrong_k", sidecar_edit([](auto& j) {
         j["k"] = 7;
         j["columns"] = 7;
       }),
       rec, "q.f32"},
      {"sidecar_k_not_a_number", sidecar_edit([](auto& j) { j["k"] = "six"; }), rec, "k"},
      {"sidecar_negative_rate", sidecar_edit([](auto& j) { j["rate_hz"] = -5; }), rec, "rate_hz"},
      {"sidecar_bad_columns", sidecar_edit([](auto& j) { j["columns"] = 5; }), rec, "columns"},
      {"reconstruct_mean_from_missing", none,
       "pca reconstruct --basis basis.json --params p.f32 --mean-from nope.c3d --out o.c3d",
       "nope.c3d"},
      {"reconstruct_out_is_params", none,
       "pca reconstruct --basis basis.json --speaker a --params p.f32 --out p.f32", "p.f32"},
      // pca evaluate
      {"evaluate_garbage_take", file("g.trc", "PathFileType\t4\n"),
       "pca evaluate --speaker a=g.trc --out ev", "g.trc"},
      {"evaluate_unknown_drop_everything", none,
       "pca evaluate --speaker a=take.c3d --drop '.*' --out ev", "drop"},
      // retarget: characters
      {"character_missing", none,
       "retarget --character nope.glb --map map.json --markers take.c3d --out o.glb", "nope.glb"},
      {"character_garbage", file("g.glb", "glTF garbage that is not a glb"),
       "retarget --character g.glb --map map.json --markers take.c3d --out o.glb", "g.glb"},
      {"character_truncated",
       [](const std::string& d) {
         const std::string b = slurp(d + "/char.glb");
         write(d + "/cut.glb", b.substr(0, b.size() / 2));
       },
       "retarget --character cut.glb --map map.json --markers take.c3d --out o.glb", "cut.glb"},
      {"character_obj_folder_mismatch",
       [](const std::string& d) {
         fs::create_directory(d + "/face");
         write(d + "/face/neutral.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
         write(d + "/face/smile.obj", "v 0 0 0\nv 1 0 0\nf 1 2 2\n");
       },
       "retarget --character face --map map.json --markers take.c3d --out o.glb", "smile.obj"},
      {"character_obj_folder_garbage",
       [](const std::string& d) {
         fs::create_directory(d + "/face2");
         write(d + "/face2/neutral.obj", "v 0 0 zero\nf 1 2 3\n");
       },
       "retarget --character face2 --map map.json --markers take.c3d --out o.glb", "neutral.obj"},
      // retarget: maps
      {"map_not_json", file("bad.map.json", "[1, 2"),
       rt.substr(0, rt.find("--map")) + "--map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json"},
      // Issue 23: case 6, an unknown solver type names the map and the field; case 11, a
      // missing output folder says so.
      {"map_unknown_solver_type",
       map_edit([](auto& j) { j["solver"]["type"] = "quadratic_magic"; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json: solver.type: expected one of blendshape"},
      // Case 11: a map copied away from its neutral take says the path is the map's folder's.
      {"map_moved_from_its_take",
       map_edit([](auto& j) { j["neutral"]["take"] = "../elsewhere/take.c3d"; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "is relative to the map's folder"},
      // Case 11: a folder given as a take, and an empty folder as a character.
      {"take_is_a_folder", [](const std::string& d) { fs::create_directories(d + "/takes"); },
       "retarget --character char.glb --map map.json --markers takes --out o.glb",
       "takes: a folder; expected a take file"},
      {"character_folder_without_objs",
       [](const std::string& d) { fs::create_directories(d + "/empty"); },
       "retarget --character empty --map map.json --markers take.c3d --out o.glb",
       "empty: a folder without .obj files"},
      {"out_folder_missing", none,
       "retarget --character char.glb --map map.json --markers take.c3d --out nofolder/o.glb",
       "the folder nofolder does not exist"},
      // Case 1: a map made for another character (its made_for) is refused by name.
      {"map_made_for_another_character", map_edit([](auto& j) {
         j["made_for"] = {{"character", "villain.glb"}, {"mesh_vertices", 1234}};
       }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json: made_for: made for villain.glb (mesh of 1234 vertices), not for char.glb"},
      // Case 7: an absurd inline neutral position names the field; two markers at one
      // position name both.
      {"map_neutral_position_absurd", inline_neutral(1.7e308),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json: neutral.positions.ForeHead_L: expected coordinates within 1e6 mm of the "
       "origin (a face, in mm), found [1.7e+308"},
      {"map_neutral_positions_coincide", inline_neutral(0.0),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json: neutral.positions: markers 'ForeHead_M' and 'ForeHead_L' sit at the same "
       "neutral position"},
      // The subcommand pass: files of the wrong kind, arguments in the wrong order, a map
      // too small to warp, parameters of another basis, a face without shapes.
      {"character_is_a_take", none,
       "retarget --character take.c3d --map map.json --markers char.glb --out o.glb",
       "take.c3d: a marker take; expected a character"},
      {"map_is_a_character", none,
       "retarget --character char.glb --map char.glb --markers take.c3d --out o.glb",
       "char.glb: expected a JSON document (rigcast-map), found a binary glTF"},
      {"markers_is_a_character", none,
       "retarget --character char.glb --map map.json --markers char.glb --out o.glb",
       "char.glb: offset 0: format: expected a C3D"},
      {"convert_output_first", none, "convert out.trc take.c3d",
       "(the input comes first: convert IN OUT; take.c3d exists"},
      {"map_two_markers", map_edit([](auto& j) {
         j["markers"] = {j["markers"][0], j["markers"][1]};
         j.erase("stabilize");
       }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "bad.map.json: markers: expected at least 4"},
      {"params_of_another_basis", none,
       "pca reconstruct --basis other_basis.json --speaker b --params p.f32 --out o.c3d",
       "p.f32.json: basis_hash: the parameters were projected with another basis"},
      {"face_without_shapes",
       [](const std::string& d) {
         fs::create_directories(d + "/plain");
         write(d + "/plain/neutral.obj",
               "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nv 100 100 100\nf 1 2 3\nf 1 2 4\n"
               "f 2 3 5\nf 1 3 4\n");
         write(d + "/plain.map.json",
               R"({"format": "rigcast-map", "version": 1, "mesh": "0",
                   "markers": [{"name": "ForeHead_M", "vertex": 0}, {"name": "Chin", "vertex": 1},
                               {"name": "NoseHead", "vertex": 2}, {"name": "Mouth_Lend", "vertex": 3},
                               {"name": "Mouth_Rend", "vertex": 4}],
                   "neutral": {"take": "take.c3d"}})");
       },
       "retarget --character plain --map plain.map.json --markers take.c3d --out o.glb",
       "expected morph targets for the blendshape solver, found none (a skinned face with a jaw "
       "bone: --solver bone"},
      // Issue 24: Live Link Face CSV in.
      {"weights_not_live_link", file("cap.csv", "Timecode,BlendShapes,EyeBlinkLeft\n"),
       "retarget --character char.glb --weights cap.csv --out o.glb",
       "cap.csv: line 1: column 2: expected 'BlendShapeCount' (the Live Link Face layout), found "
       "'BlendShapes'"},
      {"weights_and_markers", none,
       "retarget --character char.glb --weights take.c3d --markers take.c3d --out o.glb",
       "--weights drives the rig directly: give it without --markers or --params"},
      {"markers_without_map", none, "retarget --character char.glb --markers take.c3d --out o.glb",
       "--map: expected a correspondence map"},
      // Case 3: --units against what the file declares is refused (unless --override-units).
      {"units_against_the_file", none, "info take.trc --units m",
       "take.trc: line 3: Units: the file declares 'mm'; --units 'm' would scale it by 1000"},
      {"units_against_a_c3d", none, "convert take.c3d o.trc --units cm",
       "take.c3d: POINT:UNITS: the file declares 'mm'; --units 'cm'"},
      {"map_wrong_version", map_edit([](auto& j) { j["version"] = 2; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "version"},
      {"map_vertex_out_of_range", map_edit([](auto& j) { j["markers"][0]["vertex"] = 99999999; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb", "vertex"},
      {"map_bad_barycentric", map_edit([](auto& j) {
         j["markers"][0] = {
             {"name", j["markers"][0]["name"]}, {"triangle", 1}, {"barycentric", {0.5, 0.5, 0.5}}};
       }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "barycentric"},
      {"map_marker_not_in_take", map_edit([](auto& j) { j["markers"][0]["name"] = "NotAMarker"; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "NotAMarker"},
      {"map_unknown_solver", map_edit([](auto& j) { j["solver"]["type"] = "muscle"; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb", "muscle"},
      {"map_unknown_kernel", map_edit([](auto& j) { j["rbf"]["kernel"] = "sinc"; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "rbf.kernel"},
      {"map_unknown_target", map_edit([](auto& j) { j["solver"]["targets"] = {"noSuchShape"}; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "noSuchShape"},
      {"map_negative_smoothing", map_edit([](auto& j) { j["solver"]["smoothing"] = -1; }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb",
       "smoothing"},
      {"map_joint_not_a_node", map_edit([](auto& j) {
         j["solver"]["type"] = "bone";
         j["solver"]["joints"] = {{{"name", "NoBone"}}};
       }),
       "retarget --character char.glb --map bad.map.json --markers take.c3d --out o.glb", "NoBone"},
      {"map_bone_without_joints", map_edit([](auto& j) { j["solver"].erase("joints"); }),
       "retarget --character char.glb --map bad.map.json --solver bone --markers take.c3d --out "
       "o.glb",
       "solver.joints"},
      {"map_hinge_limits_reversed", map_edit([](auto& j) {
         j["solver"]["joints"] = {
             {{"name", "Bip01 MJaw"}, {"hinge", {{"axis", {0, 0, 1}}, {"min", 20}, {"max", -20}}}}};
       }),
       "retarget --character char.glb --map bad.map.json --solver bone --markers take.c3d --out "
       "o.glb",
       "hinge"},
      // retarget: inputs and arguments
      {"retarget_garbage_take", file("g.csv", "frame,time,a_x\n1,0,zz\n"),
       rt + "--markers g.csv --out o.glb", "g.csv"},
      {"retarget_unknown_solver_flag", none, rt + "--solver muscle --markers take.c3d --out o.glb",
       "muscle"},
      {"retarget_params_without_basis", none, rt + "--params p.f32 --out o.glb", "--basis"},
      {"retarget_params_wrong_basis_speaker", none,
       rt + "--params p.f32 --basis basis.json --speaker zz --out o.glb", "zz"},
      {"retarget_out_is_map", none, rt + "--markers take.c3d --out map.json", "map.json"},
      {"retarget_out_unknown_extension", none, rt + "--markers take.c3d --out o.fbx", "o.fbx"},
      // map init
      {"map_init_two_landmarks", none,
       "map init --markers take.c3d --character char.glb --landmark Chin=3441 --landmark "
       "NoseHead=3425 --out m.json",
       "landmark"},
      {"map_init_landmark_vertex_range", none,
       "map init --markers take.c3d --character char.glb --landmark Chin=3441 --landmark "
       "NoseHead=3425 --landmark ForeHead_M=99999999 --out m.json",
       "99999999"},
      {"map_init_landmark_unknown_marker", none,
       "map init --markers take.c3d --character char.glb --landmark Chin=3441 --landmark "
       "NoseHead=3425 --landmark Nope=1 --out m.json",
       "Nope"},
      {"map_init_landmark_malformed", none,
       "map init --markers take.c3d --character char.glb --landmark Chin --landmark NoseHead=3425 "
       "--landmark ForeHead_M=1 --out m.json",
       "Chin"},
      {"map_init_frame_out_of_range", none,
       "map init --markers take.c3d --frame 5000 --character char.glb --landmark Chin=3441 "
       "--landmark NoseHead=3425 --landmark ForeHead_M=4241 --out m.json",
       "frame"},
      // perception
      {"votes_bad_header", file("v.csv", "subject,sentence\n1,2\n"),
       "perception analyze v.csv --out an", "v.csv"},
      {"votes_bad_answer",
       file("v.csv",
            "subject,sentence,target,method,bin,k,original_side,answer\n1,1,a,m,1,3,left,maybe\n"),
       "perception analyze v.csv --out an", "v.csv"},
      {"votes_bin_out_of_range",
       file("v.csv",
            "subject,sentence,target,method,bin,k,original_side,answer\n1,1,a,m,0,3,left,same\n"),
       "perception analyze v.csv --out an", "v.csv"},
      {"wilcoxon_not_a_number", none, "perception wilcoxon --x 1,2,x --y 1,2,3", "--x"},
      {"wilcoxon_lengths_differ", none, "perception wilcoxon --x 1,2,3 --y 1,2", "y has 2"},
      {"wilcoxon_bad_mode", none, "perception wilcoxon --x 1,2,3 --y 3,2,1 --mode fast", "fast"},
      {"simulate_missing_plan", none, "perception simulate --plan nope --out v.csv", "nope"},
      {"plan_missing_eval", none, "perception plan --eval nope --sentences 2 --subjects 4 --out pl",
       "nope"},
      {"render_missing_plan", none,
       "perception render --plan nope --basis basis.json --speaker a=take.c3d --out vid", "nope"},
      {"plan_too_many_subjects", none,
       "perception plan --eval nope --sentences 2 --subjects 1000000000 --out pl",
       "--subjects: expected <= 100000"},
      {"plan_too_many_trials", none,
       "perception plan --eval nope --sentences 100000 --subjects 100000 --out pl", "trials"},
      {"render_too_wide", none,
       "perception render --plan nope --basis basis.json --speaker a=take.c3d --out vid "
       "--width 100000",
       "--width"},
      {"render_too_high", none,
       "perception render --plan nope --basis basis.json --speaker a=take.c3d --out vid "
       "--height 8194",
       "--height"},
      {"votes_too_many_bins",
       file(
           "v.csv",
           "subject,sentence,target,method,bin,k,original_side,answer\n1,1,a,m,1000,3,left,same\n"),
       "perception analyze v.csv --out an", "v.csv:2: bin: expected 1..100"},
      {"wilcoxon_exact_too_large", none,
       "perception wilcoxon --mode exact --x " + exact_x + " --y " + exact_y,
       "--mode exact: n = 2001"},
      // info on characters
      {"info_garbage_glb", file("g.glb", "glTF\x02\x00\x00\x00garbage"), "info g.glb", "g.glb"},
      {"info_empty_folder", [](const std::string& d) { fs::create_directory(d + "/empty"); },
       "info empty", "empty"},
  };
}

TEST_F(BadCommands, EveryCaseFailsCleanly) {
  const auto all = cases();
  std::cout << all.size() << " bad-input cases across the CLI\n";
  int n = 0;
  for (const Case& c : all) {
    SCOPED_TRACE(c.name);
    const std::string d = dir_->file("case_" + c.name);
    fs::create_directory(d);
    for (const char* f : {"take.c3d", "take.trc", "basis.json", "other_basis.json", "p.f32",
                          "p.f32.json", "map.json", "char.glb"})
      fs::copy_file(dir_->file(f), d + "/" + f);
    c.setup(d);
    const auto before = listing(d);
    const RunResult r = rigcast(c.args, d);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(test::valid_utf8(r.err)) << c.args << ": stderr must be valid UTF-8\n" << r.err;
    std::vector<std::string> errors;
    std::istringstream lines(r.err);
    for (std::string line; std::getline(lines, line);)
      if (line.rfind("rigcast: warning:", 0) != 0) errors.push_back(line);
    EXPECT_EQ(errors.size(), 1u) << c.args << "\n" << r.err;
    if (errors.size() != 1) continue;
    EXPECT_EQ(errors[0].rfind("rigcast: ", 0), 0u) << errors[0];
    EXPECT_NE(errors[0].find(c.expect), std::string::npos) << c.args << "\n" << errors[0];
    EXPECT_EQ(listing(d), before) << "output left behind";
    ++n;
  }
  EXPECT_GE(n, 60);
}

}  // namespace
}  // namespace rigcast
