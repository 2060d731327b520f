#pragma once
// Our model file ("*.s2dm"): a network's architecture + preprocessing
// (ModelSpec), free-text notes and its named weights. Torch-free, so tools can
// inspect a model without LibTorch. Layout (all integers little-endian):
//
//   char[8]  "S2DMODEL"
//   u32      format version (kModelFileVersion)
//   u32 n, n bytes   ModelSpec as text, one "key: value" per line (vectors
//                    comma-separated), every ModelSpec field present
//   u32 n, n bytes   notes (UTF-8, free text: provenance, training command)
//   u32      tensor count, then per tensor:
//     u32 n, n bytes name (the authors' state-dict name, e.g. conv1.weight)
//     u8 dtype (1 = f32, 2 = f16)   u8 ndim   i64[ndim] shape
//     raw values, little-endian, row-major (product(shape) * 4 or 2 bytes)
//   char[8]  "S2DEND\0\0"
//   u32      CRC-32 (zlib's) of every byte before it (format 2 on)
//
// Format 1 is format 2 without the checksum: it still loads, with a warning
// that corruption cannot be detected (`python3 scripts/s2d_model_file.py
// upgrade IN OUT` adds the checksum, bytes otherwise unchanged). A checksum
// mismatch is an error saying the file is corrupted, raised before the spec or
// any tensor is parsed.
//
// Weights are conv/BN parameters and BN running statistics (no
// num_batches_tracked). f16 storage halves the file; readers return f32.
// scripts/s2d_model_file.py reads and writes the same format.
#include <cstdint>
#include <string>
#include <vector>

#include "s2d/densify/model_spec.h"

namespace s2d {

constexpr uint32_t kModelFileVersion = 2;  // the version written
// The name s2d and its scripts give model files; a file loads whatever its name.
constexpr const char* kModelFileExtension = ".s2dm";

struct ModelTensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> values;  // product(shape) values, row-major
};

struct ModelFile {
  uint32_t format_version = kModelFileVersion;
  ModelSpec spec;
  std::string notes;
  std::vector<ModelTensor> tensors;
};

// Atomic; writes kModelFileVersion whatever file.format_version says.
// fp16_storage rounds values to half precision on disk.
void WriteModelFile(const std::string& path, const ModelFile& file, bool fp16_storage);
// Throws s2d::Error "<path>: <problem>" for a missing, truncated or corrupt
// file, another format version, or a spec that fails ModelSpec::Check().
ModelFile ReadModelFile(const std::string& path);
// True for a readable file that starts with the model file magic, whatever its
// name: a model is told by its content, not by kModelFileExtension.
bool IsModelFile(const std::string& path);

// The spec text block ("key: value" lines) and its parser; the parser names
// `origin` in errors and rejects unknown or missing keys.
std::string ModelSpecToText(const ModelSpec& spec);
ModelSpec ModelSpecFromText(const std::string& text, const std::string& origin);
// "encoder_layers=18, first_layer=conv, decoder=upproj, modality=rgbd" for messages.
std::string ArchitectureSummary(const ModelSpec& spec);

}  // namespace s2d
