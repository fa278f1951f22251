// cpo-vccs: VCCS supervoxels (Papon et al. 2013) from the Point Cloud Library, for cpo's
// supervoxel benchmark (analysis/supervoxel_baselines.py runs it; `make setup` builds it
// when Debian's libpcl-dev is installed).
//
// usage: cpo-vccs IN OUT VOXEL_RES SEED_RES [COLOR SPATIAL NORMAL [SINGLE_CAMERA]]
//   IN   little-endian binary: uint64 N, then N records of 6 float32 (x y z r g b; colour 0-255)
//   OUT  N int32 labels, one per input point in input order: 0..K-1, -1 where VCCS left
//        the point without a supervoxel
//   the importances default to PCL's own (colour 0.1, spatial 0.4, normal 1.0); SINGLE_CAMERA
//   1 (PCL's default) treats the cloud as one view from the origin.
// prints "points N supervoxels K seconds T" on stdout (T: the segmentation alone).
#include <pcl/point_types.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s IN OUT VOXEL_RES SEED_RES [COLOR SPATIAL NORMAL [SINGLE_CAMERA]]\n", argv[0]);
    return 2;
  }
  const float voxel = std::strtof(argv[3], nullptr), seed = std::strtof(argv[4], nullptr);
  const float color = argc > 5 ? std::strtof(argv[5], nullptr) : 0.1f;
  const float spatial = argc > 6 ? std::strtof(argv[6], nullptr) : 0.4f;
  const float normal = argc > 7 ? std::strtof(argv[7], nullptr) : 1.0f;
  const bool single = argc > 8 ? std::atoi(argv[8]) != 0 : true;
  if (!(voxel > 0) || !(seed > 0)) {
    std::fprintf(stderr, "cpo-vccs: resolutions must be > 0, got %s %s\n", argv[3], argv[4]);
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "rb");
  if (!in) { std::perror(argv[1]); return 2; }
  std::uint64_t n = 0;
  if (std::fread(&n, sizeof n, 1, in) != 1 || n > (1ull << 31)) {
    std::fprintf(stderr, "cpo-vccs: %s: bad header\n", argv[1]);
    return 2;
  }
  std::vector<float> rec(static_cast<size_t>(n) * 6);
  if (std::fread(rec.data(), sizeof(float), rec.size(), in) != rec.size()) {
    std::fprintf(stderr, "cpo-vccs: %s: expected %llu points\n", argv[1], static_cast<unsigned long long>(n));
    return 2;
  }
  std::fclose(in);
  pcl::PointCloud<pcl::PointXYZRGBA>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZRGBA>);
  cloud->resize(n);
  for (size_t i = 0; i < n; ++i) {
    auto& p = (*cloud)[i];
    p.x = rec[6 * i]; p.y = rec[6 * i + 1]; p.z = rec[6 * i + 2];
    p.r = static_cast<std::uint8_t>(rec[6 * i + 3]);
    p.g = static_cast<std::uint8_t>(rec[6 * i + 4]);
    p.b = static_cast<std::uint8_t>(rec[6 * i + 5]);
    p.a = 255;
  }
  const auto t0 = std::chrono::steady_clock::now();
  pcl::SupervoxelClustering<pcl::PointXYZRGBA> vccs(voxel, seed);
  vccs.setUseSingleCameraTransform(single);
  vccs.setInputCloud(cloud);
  vccs.setColorImportance(color);
  vccs.setSpatialImportance(spatial);
  vccs.setNormalImportance(normal);
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZRGBA>::Ptr> clusters;
  vccs.extract(clusters);
  pcl::PointCloud<pcl::PointXYZL>::Ptr labeled = vccs.getLabeledCloud();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // PCL labels from 1, 0 = none; renumber densely in order of label
  std::map<std::uint32_t, std::int32_t> dense;
  for (const auto& kv : clusters) {
    const std::int32_t next = static_cast<std::int32_t>(dense.size());
    dense[kv.first] = next;
  }
  std::vector<std::int32_t> out(n, -1);
  if (labeled->size() != n) {
    std::fprintf(stderr, "cpo-vccs: PCL labelled %zu of %llu points\n", labeled->size(),
                 static_cast<unsigned long long>(n));
    return 1;
  }
  for (size_t i = 0; i < n; ++i) {
    const auto it = dense.find((*labeled)[i].label);
    if ((*labeled)[i].label != 0 && it != dense.end()) out[i] = it->second;
  }
  std::FILE* o = std::fopen(argv[2], "wb");
  if (!o || std::fwrite(out.data(), sizeof(std::int32_t), n, o) != n || std::fclose(o) != 0) {
    std::perror(argv[2]);
    return 2;
  }
  std::printf("points %llu supervoxels %zu seconds %.6f\n", static_cast<unsigned long long>(n), clusters.size(), secs);
  return 0;
}
