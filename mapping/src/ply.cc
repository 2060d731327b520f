// PLY reader and writer for coloured point clouds (no PCL needed for our own files).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/mapping/dense_map.h"

namespace s2d {
namespace {

constexpr size_t kProgressChunk = 1 << 16;  // points between on_progress calls

bool HostIsLittleEndian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

void PutFloatLe(std::string& out, float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}

// The header up to the vertex colours, which clouds and meshes share.
std::string VertexHeader(const PlyWriteOptions& options, size_t vertices) {
  std::ostringstream header;
  header << "ply\nformat " << (options.binary ? "binary_little_endian" : "ascii") << " 1.0\n"
         << "comment written by s2d (sparse-to-dense)\n"
         << "element vertex " << vertices << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  return header.str();
}

// A vertex's position and colour; as text without the line end, so that a
// cloud can append its normal.
void AppendVertex(std::string& out, const Eigen::Vector3f& p, const cv::Vec3b& c, bool binary) {
  if (binary) {
    for (int k = 0; k < 3; ++k) PutFloatLe(out, p[k]);
    for (int k = 0; k < 3; ++k) out.push_back(static_cast<char>(c[k]));
    return;
  }
  char line[96];
  const int n = std::snprintf(line, sizeof(line), "%.9g %.9g %.9g %d %d %d", p.x(), p.y(), p.z(),
                              c[0], c[1], c[2]);
  out.append(line, n);
}

// Atomically writes `header`, then the body: body(chunk, flush) appends to
// chunk and calls flush() to write it out, which checks the write.
template <class Body>
void WritePlyFile(const std::string& path, const std::string& header, Body body) {
  AtomicWrite(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) ThrowFileError(tmp, "cannot open for writing");
    out << header;
    std::string chunk;
    const auto flush = [&] {
      out.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
      if (!out) ThrowFileError(tmp, "write failed (disk full?)");
      chunk.clear();
    };
    body(chunk, flush);
    flush();
    out.close();
    if (!out) ThrowFileError(tmp, "write failed");
  });
}

}  // namespace

void WritePly(const std::string& path, const PointCloud& cloud, const PlyWriteOptions& options) {
  Require(!cloud.HasColors() || cloud.colors.size() == cloud.size(),
          path + ": PointCloud colors and points differ in size");
  Require(!cloud.HasNormals() || cloud.normals.size() == cloud.size(),
          path + ": PointCloud normals and points differ in size");
  const bool normals = options.write_normals && cloud.HasNormals();
  std::string header = VertexHeader(options, cloud.size());
  if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  header += "end_header\n";
  WritePlyFile(path, header, [&](std::string& chunk, const auto& flush) {
    char line[96];
    for (size_t begin = 0; begin < cloud.size(); begin += kProgressChunk) {
      const size_t end = std::min(cloud.size(), begin + kProgressChunk);
      for (size_t i = begin; i < end; ++i) {
        const cv::Vec3b c = cloud.HasColors() ? cloud.colors[i] : cv::Vec3b(200, 200, 200);
        AppendVertex(chunk, cloud.points[i], c, options.binary);
        if (normals && options.binary) {
          for (int k = 0; k < 3; ++k) PutFloatLe(chunk, cloud.normals[i][k]);
        } else if (normals) {
          const Eigen::Vector3f& q = cloud.normals[i];
          const int n = std::snprintf(line, sizeof(line), " %.7g %.7g %.7g", q.x(), q.y(), q.z());
          chunk.append(line, n);
        }
        if (!options.binary) chunk.push_back('\n');
      }
      flush();
      if (options.on_progress) options.on_progress(end);
    }
  });
}

void WritePly(const std::string& path, const TriangleMesh& mesh, const PlyWriteOptions& options) {
  Require(mesh.colors.empty() || mesh.colors.size() == mesh.vertices.size(),
          path + ": TriangleMesh colors and vertices differ in size");
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    Require(t.minCoeff() >= 0 && t.maxCoeff() < n,
            path + ": TriangleMesh has a triangle with a vertex index outside [0, " +
                std::to_string(n) + ")");
  }
  const std::string header = VertexHeader(options, mesh.vertices.size()) + "element face " +
                             std::to_string(mesh.triangles.size()) +
                             "\nproperty list uchar int vertex_indices\nend_header\n";
  WritePlyFile(path, header, [&](std::string& chunk, const auto& flush) {
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      const cv::Vec3b c = mesh.colors.empty() ? cv::Vec3b(200, 200, 200) : mesh.colors[i];
      AppendVertex(chunk, mesh.vertices[i], c, options.binary);
      if (!options.binary) chunk.push_back('\n');
      if (chunk.size() > (1 << 20)) flush();
    }
    char line[64];
    for (const Eigen::Vector3i& t : mesh.triangles) {
      if (options.binary) {
        chunk.push_back(3);
        for (int k = 0; k < 3; ++k) {
          const uint32_t v = static_cast<uint32_t>(t[k]);
          for (int b = 0; b < 4; ++b) chunk.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
        }
      } else {
        const int len = std::snprintf(line, sizeof(line), "3 %d %d %d\n", t[0], t[1], t[2]);
        chunk.append(line, len);
      }
      if (chunk.size() > (1 << 20)) flush();
    }
  });
}

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool ParseType(const std::string& name, PlyType* type) {
  static const std::pair<const char*, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},     {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},   {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16}, {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},   {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32},
      {"double", PlyType::kFloat64}, {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kTypes) {
    if (name == n) {
      *type = t;
      return true;
    }
  }
  return false;
}

int TypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8: return 1;
    case PlyType::kInt16:
    case PlyType::kUint16: return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 0;
}

bool IsFloatType(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

struct Property {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> properties;
};

// Reads one binary scalar (either byte order) as double.
double ReadBinary(const char* data, PlyType type, bool swap) {
  uint8_t bytes[8];
  const int n = TypeSize(type);
  for (int i = 0; i < n; ++i) bytes[i] = static_cast<uint8_t>(data[swap ? n - 1 - i : i]);
  switch (type) {
    case PlyType::kInt8: { int8_t v; std::memcpy(&v, bytes, 1); return v; }
    case PlyType::kUint8: return bytes[0];
    case PlyType::kInt16: { int16_t v; std::memcpy(&v, bytes, 2); return v; }
    case PlyType::kUint16: { uint16_t v; std::memcpy(&v, bytes, 2); return v; }
    case PlyType::kInt32: { int32_t v; std::memcpy(&v, bytes, 4); return v; }
    case PlyType::kUint32: { uint32_t v; std::memcpy(&v, bytes, 4); return v; }
    case PlyType::kFloat32: { float v; std::memcpy(&v, bytes, 4); return v; }
    case PlyType::kFloat64: { double v; std::memcpy(&v, bytes, 8); return v; }
  }
  return 0;
}

// Reads the vertices into *cloud and, when faces is not null, the faces
// (fanned into triangles) into *faces.
void ReadPlyFile(const std::string& path, PointCloud* cloud_out, std::vector<Eigen::Vector3i>* faces) {
  PointCloud& cloud = *cloud_out;
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowFileError(path, "cannot open PLY file");
  std::string line;
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r")) {
    ThrowFileError(path, "not a PLY file (first line is not 'ply')", 1);
  }
  std::string format;
  std::vector<Element> elements;
  int line_number = 1;
  bool header_done = false;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream s(line);
    std::string keyword;
    s >> keyword;
    if (keyword == "end_header") {
      header_done = true;
      break;
    }
    if (keyword == "comment" || keyword == "obj_info" || keyword.empty()) continue;
    if (keyword == "format") {
      s >> format;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        ThrowFileError(path, "unknown PLY format '" + format + "'", line_number);
    } else if (keyword == "element") {
      Element e;
      long long count = -1;
      s >> e.name >> count;
      if (!s || count < 0) ThrowFileError(path, "bad element line '" + line + "'", line_number);
      e.count = static_cast<size_t>(count);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty()) ThrowFileError(path, "property before any element", line_number);
      Property p;
      std::string type;
      s >> type;
      if (type == "list") {
        std::string count_type, item_type;
        s >> count_type >> item_type >> p.name;
        p.is_list = true;
        if (!ParseType(count_type, &p.count_type) || !ParseType(item_type, &p.type))
          ThrowFileError(path, "bad list property '" + line + "'", line_number);
      } else {
        s >> p.name;
        if (!ParseType(type, &p.type))
          ThrowFileError(path, "unknown property type '" + type + "'", line_number);
      }
      if (p.name.empty()) ThrowFileError(path, "property without a name", line_number);
      elements.back().properties.push_back(p);
    } else {
      ThrowFileError(path, "unknown header line '" + line + "'", line_number);
    }
  }
  if (!header_done) ThrowFileError(path, "PLY header has no end_header (truncated?)");
  if (format.empty()) ThrowFileError(path, "PLY header has no format line");

  const bool ascii = format == "ascii";
  const bool swap = (format == "binary_little_endian") != HostIsLittleEndian();
  for (const Element& e : elements) {
    const bool is_vertex = e.name == "vertex";
    int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1, inx = -1, iny = -1, inz = -1;
    for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
      const std::string& n = e.properties[k].name;
      if (e.properties[k].is_list) continue;
      if (n == "x") ix = k;
      if (n == "y") iy = k;
      if (n == "z") iz = k;
      if (n == "red" || n == "r") ir = k;
      if (n == "green" || n == "g") ig = k;
      if (n == "blue" || n == "b") ib = k;
      if (n == "nx") inx = k;
      if (n == "ny") iny = k;
      if (n == "nz") inz = k;
    }
    const bool is_face = e.name == "face" && faces != nullptr;
    int iface = -1;
    for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
      const std::string& n = e.properties[k].name;
      if (e.properties[k].is_list && (n == "vertex_indices" || n == "vertex_index")) iface = k;
    }
    std::vector<int> polygon;
    const auto add_polygon = [&](size_t i) {
      if (polygon.size() < 3)
        ThrowFileError(path, "face " + std::to_string(i) + " has fewer than 3 vertices");
      for (size_t j = 1; j + 1 < polygon.size(); ++j)
        faces->emplace_back(polygon[0], polygon[j], polygon[j + 1]);
    };
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0))
      ThrowFileError(path, "vertex element has no x, y, z properties");
    const bool colors = is_vertex && ir >= 0 && ig >= 0 && ib >= 0;
    const bool normals = is_vertex && inx >= 0 && iny >= 0 && inz >= 0;
    if (is_vertex) {
      cloud.points.reserve(e.count);
      if (colors) cloud.colors.reserve(e.count);
      if (normals) cloud.normals.reserve(e.count);
    }
    std::vector<double> values(e.properties.size());
    std::string record;
    for (size_t i = 0; i < e.count; ++i) {
      if (ascii) {
        if (!std::getline(in, record))
          ThrowFileError(path, "truncated: " + e.name + " " + std::to_string(i) + " of " +
                                   std::to_string(e.count) + " missing");
        std::istringstream s(record);
        for (size_t k = 0; k < e.properties.size(); ++k) {
          const Property& p = e.properties[k];
          if (p.is_list) {
            double n = 0, dummy;
            s >> n;
            if (is_face && static_cast<int>(k) == iface) polygon.clear();
            for (int j = 0; j < static_cast<int>(n); ++j) {
              s >> dummy;
              if (is_face && static_cast<int>(k) == iface) polygon.push_back(static_cast<int>(dummy));
            }
          } else {
            s >> values[k];
          }
        }
        if (!s) ThrowFileError(path, "bad " + e.name + " record " + std::to_string(i) + ": '" +
                                         record + "'");
      } else {
        for (size_t k = 0; k < e.properties.size(); ++k) {
          const Property& p = e.properties[k];
          char buf[8];
          if (p.is_list) {
            if (!in.read(buf, TypeSize(p.count_type))) break;
            const double n = ReadBinary(buf, p.count_type, swap);
            if (n < 0) ThrowFileError(path, "negative list length");
            if (is_face && static_cast<int>(k) == iface) {
              polygon.clear();
              for (int j = 0; j < static_cast<int>(n); ++j) {
                if (!in.read(buf, TypeSize(p.type))) break;
                polygon.push_back(static_cast<int>(ReadBinary(buf, p.type, swap)));
              }
            } else {
              in.ignore(static_cast<std::streamsize>(n) * TypeSize(p.type));
            }
          } else {
            if (!in.read(buf, TypeSize(p.type))) break;
            values[k] = ReadBinary(buf, p.type, swap);
          }
        }
        if (!in)
          ThrowFileError(path, "truncated: " + e.name + " " + std::to_string(i) + " of " +
                                   std::to_string(e.count) + " is incomplete");
      }
      if (is_face && iface >= 0) add_polygon(i);
      if (!is_vertex) continue;
      cloud.points.emplace_back(static_cast<float>(values[ix]), static_cast<float>(values[iy]),
                                static_cast<float>(values[iz]));
      if (colors) {
        cv::Vec3b c;
        const int idx[3] = {ir, ig, ib};
        for (int k = 0; k < 3; ++k) {
          double v = values[idx[k]];
          if (IsFloatType(e.properties[idx[k]].type)) v *= 255.0;  // float colours are [0, 1]
          c[k] = static_cast<uint8_t>(std::lround(std::min(255.0, std::max(0.0, v))));
        }
        cloud.colors.push_back(c);
      }
      if (normals) {
        cloud.normals.emplace_back(static_cast<float>(values[inx]), static_cast<float>(values[iny]),
                                   static_cast<float>(values[inz]));
      }
    }
  }
}

}  // namespace

PointCloud ReadPly(const std::string& path) {
  PointCloud cloud;
  ReadPlyFile(path, &cloud, nullptr);
  return cloud;
}

TriangleMesh ReadMeshPly(const std::string& path) {
  PointCloud cloud;
  TriangleMesh mesh;
  ReadPlyFile(path, &cloud, &mesh.triangles);
  const int n = static_cast<int>(cloud.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    if (mesh.triangles[i].minCoeff() < 0 || mesh.triangles[i].maxCoeff() >= n)
      ThrowFileError(path, "face " + std::to_string(i) + " has a vertex index outside [0, " +
                               std::to_string(n) + ")");
  }
  mesh.vertices = std::move(cloud.points);
  mesh.colors = std::move(cloud.colors);
  return mesh;
}

}  // namespace s2d
