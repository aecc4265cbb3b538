// glTF scenes over HTTP (API.md: model/gltf-binary, model/gltf+json,
// ?width=&height=): real rt-server on a loopback port; Debian's
// assimp-testmodels supply the files (the tests skip without them).

#include <filesystem>

#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kModels = "/usr/share/assimp/models/glTF2";

class Gltf : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = std::make_unique<ServerProcess>(std::vector<std::string>{}, "gltf_test"); }
  static void TearDownTestSuite() { server_.reset(); }
  void SetUp() override {
    if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  }

  httplib::Client cli() { return server_->client(); }

  static std::string model(const std::string& rel) { return read_file((kModels / rel).string()); }

  // A self-contained .gltf (data: URIs) to change.
  static json embedded_box() { return json::parse(model("BoxTextured-glTF-Embedded/BoxTextured.gltf")); }

  // The 400 of a bad glTF: its first error's path starts with `pointer`; the
  // server still answers afterwards.
  void expect_invalid(const std::string& body, const char* type, const std::string& pointer, int status = 400) {
    auto c = cli();
    auto r = c.Post("/v1/jobs?width=32&height=24", body, type);
    expect_problem(r, status);
    ASSERT_TRUE(r);
    const json j = json::parse(r->body);
    ASSERT_TRUE(j.contains("errors")) << r->body;
    ASSERT_FALSE(j["errors"].empty()) << r->body;
    EXPECT_EQ(j["errors"][0].value("path", std::string("?")).rfind(pointer, 0), 0u) << r->body;
    auto h = c.Get("/healthz");
    ASSERT_TRUE(h);
    EXPECT_EQ(h->status, 200);
  }

  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> Gltf::server_;

TEST_F(Gltf, RenderGlbToPng) {
  auto c = cli();
  auto r = c.Post("/v1/render?width=40&height=30", model("BoxTextured-glTF-Binary/BoxTextured.glb"), "model/gltf-binary");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(r->get_header_value("X-Image-Width"), "40");
}

TEST_F(Gltf, JobFromEmbeddedGltfAndAnEngineGlb) {
  auto c = cli();
  for (const auto& [body, type] : {std::pair{model("BoxTextured-glTF-Embedded/BoxTextured.gltf"), "model/gltf+json"},
                                   std::pair{model("2CylinderEngine-glTF-Binary/2CylinderEngine.glb"), "model/gltf-binary"}}) {
    auto r = c.Post("/v1/jobs?width=48&height=32&samples=2", body, type);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const json j = json::parse(r->body);
    EXPECT_EQ(j["width"], 48);
    EXPECT_EQ(j["height"], 32);
    const json done = wait_terminal(c, j["id"]);
    EXPECT_EQ(done["state"], "succeeded") << done.dump();
  }
}

TEST_F(Gltf, SizeIsRequiredAndLimited) {
  auto c = cli();
  const std::string glb = model("BoxTextured-glTF-Binary/BoxTextured.glb");
  auto r = c.Post("/v1/jobs", glb, "model/gltf-binary");
  expect_problem(r, 400);
  EXPECT_NE(r->body.find("width and height"), std::string::npos) << r->body;
  expect_problem(c.Post("/v1/jobs?width=0&height=10", glb, "model/gltf-binary"), 400);
  expect_problem(c.Post("/v1/jobs?width=1000000&height=10", glb, "model/gltf-binary"), 413);
}

TEST_F(Gltf, BrokenFilesGetTheirError) {
  expect_invalid(model("BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb"), "model/gltf-binary", "/accessors/");
  expect_invalid(model("RecursiveNodes/RecursiveNodes.gltf"), "model/gltf+json", "/nodes/1/children/0");
  expect_invalid(model("SchemaFailures/sceneWrongType.gltf"), "model/gltf+json", "/scene");
  expect_invalid(model("TestNoRootNode/NoScene.gltf"), "model/gltf+json", "/scenes");
  expect_invalid(model("wrongTypes/badArray.gltf"), "model/gltf+json", "/meshes/0/primitives");
  json doc = embedded_box();
  doc["accessors"][0]["count"] = 4000000000LL;
  expect_invalid(doc.dump(), "model/gltf+json", "/accessors/0/count");
  const std::string glb = model("BoxTextured-glTF-Binary/BoxTextured.glb");
  expect_invalid(glb.substr(0, glb.size() / 2), "model/gltf-binary", "");  // truncated GLB
  expect_invalid("{\"asset\": [", "model/gltf+json", "");
}

// An upload never reads the server's files: each URI that names one is a 400
// at its pointer. The files exist, so a read would have succeeded.
TEST_F(Gltf, ExternalUrisAreRefused) {
  const std::vector<std::string> uris = {"../../etc/passwd", "/proc/self/environ", "/etc/hostname",
                                         (kModels / "BoxTextured-glTF/BoxTextured0.bin").string(), "BoxTextured0.bin"};
  for (const std::string& uri : uris) {
    json doc = embedded_box();
    doc["buffers"][0]["uri"] = uri;
    auto c = cli();
    auto r = c.Post("/v1/jobs?width=32&height=24", doc.dump(), "model/gltf+json");
    expect_problem(r, 400);
    ASSERT_TRUE(r);
    const json j = json::parse(r->body);
    EXPECT_EQ(j["errors"][0]["path"], "/buffers/0/uri") << r->body;
    EXPECT_NE(j["errors"][0]["message"].get<std::string>().find("names a file"), std::string::npos) << r->body;
  }
  // The .gltf whose .bin sits beside it on disk (the CLI reads it; HTTP never).
  expect_invalid(model("BoxTextured-glTF/BoxTextured.gltf"), "model/gltf+json", "/buffers/0/uri");
}

TEST_F(Gltf, OtherContentTypesStillNamed) {
  auto c = cli();
  auto r = c.Post("/v1/jobs", "x", "model/obj");
  expect_problem(r, 415);
  EXPECT_NE(r->body.find("model/gltf-binary"), std::string::npos);
}

}  // namespace
}  // namespace rt::test
