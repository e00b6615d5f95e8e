tar xJf gpu-pack/bin.txz
ncu --clock-control none -k "regex:pairs_poly_friction" --launch-skip 200 --launch-count 1 --section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats --section MemoryWorkloadAnalysis --section SchedulerStats --section SourceCounters gpu-bin/blaze bench --device cuda --shape cube --sizes 1e5 --steps 10 --repeats 1 > $OUT/ncu_cube_pairs.txt 2>&1
ncu --clock-control none -k "regex:gather_poly_friction" --launch-skip 200 --launch-count 1 --section SpeedOfLight --section Occupancy --section LaunchStats gpu-bin/blaze bench --device cuda --shape cube --sizes 1e5 --steps 10 --repeats 1 > $OUT/ncu_cube_gather.txt 2>&1
gpu-bin/blaze bench --device cuda --shape cube --sizes 1e5 --steps 50 --repeats 3 --out $OUT/bench_cube.json
grep -E "Duration|Throughput|Registers|Local|Occupancy|Warp Cycles|Stall|stall|Eligible|Issued|Block Size|Grid Size|spill|Spill" $OUT/ncu_cube_pairs.txt | head -60
grep -E "Duration|Registers|Occupancy" $OUT/ncu_cube_gather.txt | head
