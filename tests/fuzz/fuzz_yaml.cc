// YAML configs, read into a config struct as the apps read them
// (LoadYamlConfig: unknown keys, wrong types, then Check()).
#include "fuzz_util.h"
#include "s2d/core/synthetic.h"
#include "yaml_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = s2d::fuzz::WriteInput(data, size, "config.yaml");
  s2d::fuzz::Run([&] {
    s2d::SynthConfig config;
    s2d::app::LoadYamlConfig(path, config);
  });
  return 0;
}
