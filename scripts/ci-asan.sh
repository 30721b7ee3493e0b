#!/usr/bin/env bash
# Stage "asan": the whole suite under ASan + UBSan (preset asan: gcc, -O2 -g), building only
# pmcsim and the suites it runs. Runtime options and suppressions: scripts/ci-env.sh, .ci/*.supp.
# ctest runs once per test folder: gtest discovery runs every test binary when ctest starts, so a
# binary that cannot start under ASan would otherwise stop all the others from running too.
set -euo pipefail
source "$(dirname "$0")/ci-env.sh"
cd "$PMC_ROOT"
# Single tests not run under ASan because of their size alone (minutes under ASan on 2 cores; each
# runs in the ci stage, and the code it drives is run under ASan by a smaller test named here).
# All of them but the one marked passed under ASan once, in full (docs/RELIABILITY.md, "CI shape").
declare -A HEAVY=(
  [TrackerKinds.PredictionOnFig9ModerateAgainstTheNoiseFloor]="three fig9-timing scans with every effect, 25 s in the release build; prediction also in Prediction.* and RejectionGateTest.*"
  [TrackerKinds.OpticalSixDofWithEveryEffectAgainstTruthSixDof]="four fig9-timing scans with every effect, 25 s in the release build; the kinds' loop also in TrackerKinds.OpticalAndNavigatorSixDofOnFig9ModerateWithItsPivot"
  [FovShift.SixDofScanMatchesDirectSummation]="pineapple direct-summation reference; the FOV shift also in FovShift.SixDofTruthCorrectionEqualsTheStationaryScan and FovShift.SixDofTruthCorrectionIsExactOnTheAnalyticPath"
  [Effects.B0AgainstDirectSummation]="b0+t2star against a direct-summation reference; the engine's B0 path also in Effects.B0ImagePhaseErrorSmallIn99PercentOfObjectVoxels"
  [CliScan.QuickScanWritesReadableRaw]="a whole quick scan through the CLI; scans through the CLI also in tests/e2e (FullDisk, Interrupt) and CliScan.BadInputsExitTwoWithOneLine"
  [Scanner.CoilMapsSmoothAndNonZeroOverThePineapple]="full-size coil maps on a fine grid; coil maps also in Effects.CoilsAgainstDirectSummationWithContinuousMotion and Scanner.B1AndShimWithinStatedRanges"
  [Pineapple.RasterEqualsBruteForceSupersampling]="a brute-force supersampled reference raster; the rasteriser also in Rasterize.* and Pineapple.RotatedGridMatchesPointwiseLabels"
  [Gradnl.PineappleWithAllEffectsButB0AgainstDirectSummation]="pineapple direct-summation reference, 235 s under ASan (passed 2026-12-12); the gradnl warp also in Gradnl.StationaryAgainstDirectSummation and Gradnl.RotatedMovingScanAgainstDirectSummation"
  [BakeStaticPose.GradientNonlinearityWithABakedPose]="116 s under ASan (passed 2026-12-25); a baked pose also in BakeStaticPose.HeldObliqueScanMatchesTheAnalyticTransform, the gradnl warp in Gradnl.StationaryAgainstDirectSummation"
  [BakeStaticPose.HeldObliqueScanMatchesDirectSummation]="a direct-summation reference, past the 300 s test timeout under ASan beside the other seqsim tests; a baked pose also in BakeStaticPose.HeldObliqueScanMatchesTheAnalyticTransform and BakeStaticPose.IdentityRotationIsBitIdenticalWithTheFlagOnOrOff"
  [TimeNodes.B0AndCoilsAgainstDirectSummationWithContinuousMotion]="96 s under ASan (passed 2026-12-25); time nodes with coils also in TimeNodes.CoilsAgainstDirectSummationWithContinuousMotion, the B0 terms in CliFieldMaps.AreTheEnginesPerVoxelTerms and Effects.B0ImagePhaseErrorSmallIn99PercentOfObjectVoxels"
  [ObjectCache.OtherRasterInputsMissAndStayExact]="58 s under ASan (passed 2026-12-25); the cache also in ObjectCache.SecondScanOnTheSameGridReusesTheObjectBitForBit"
  [SpinHistory.ThroughSlabScanMatchesBruteForceDirectSummation]="per-TR brute-force recursion and direct summation, kept to the ci stage (29 s under ASan, passed 2026-12-25); the engine's spin-history path also in SpinHistory.SlabFollowsTheCorrectionAboutTheIsocentre and SpinHistory.SlabLargerThanTheObjectChangesNothing"
  [SpinHistory.ShortLeadingHoldOfARelaxedStartMatchesBruteForce]="per-TR brute-force recursion and direct summation like the through-slab one, kept to the ci stage (not yet run under ASan); history nodes in held runs also in EnginePlan.IsWhatTheEngineExecutes (its thin-slab case with spin history)"
  [SpinHistory.RevisitingMotionWithNodeReuseMatchesBruteForce]="per-TR brute-force recursion and direct summation on 512 lines, 20 s in the release build, kept to the ci stage (not yet run under ASan); the deviation's own nodes also in PoseNodes.RevisitedPosesReuseTheirNodes' scans only without spin history, the history's engine path in SpinHistory.SlabLargerThanTheObjectChangesNothing"
  [FirstPoseFrame.TruthCorrectedScanFromARotatedPoseMatchesDirectSummation]="direct-summation references, 9 s in the release build, kept to the ci stage (not yet run under ASan); the first pose's frame also in FirstPoseFrame.IsTheRotatedProblemBitForBit"
  [Gradnl.PineappleWithB0IsAtTheB0QuadratureFloor]="pineapple direct-summation reference with B0, 282 s under ASan against the 300 s test timeout (passed 2026-12-12); gradnl with the dipole maps runs under ASan in no smaller test yet"
)
cmake --preset asan >/dev/null
# Suites whose tests are all e2e (tests/CMakeLists.txt) are not built here.
e2e_suites=" $(tr '\n' ' ' <build/asan/e2e-suites.txt) "
suites=()
for t in $(cmake --build build/asan --target help | sed -n 's/^\(test_[A-Za-z0-9_]*\): .*/\1/p'); do
  [[ "$e2e_suites" == *" $t "* ]] || suites+=("$t")
done
pmc_phase asan build 1500 cmake --build build/asan -j "$PMC_JOBS" --target pmcsim "${suites[@]}" || exit 1
# Left out of each folder's ctest: the HEAVY tests, and the placeholder ctest adds for a suite it
# did not find built (SUITE_NOT_BUILT: the e2e suites).
not_built="$(for t in $e2e_suites; do printf '|%s_NOT_BUILT' "$t"; done)"
heavy_re="^($(IFS='|'; echo "${!HEAVY[*]}" | sed 's/\./\\./g')$not_built)\$"
e2e_reason="label e2e: heavy end to end, run in the ci stage only"
# The e2e tests are counted as skipped from the ci stage's build, which has every suite (from its
# top folder: ctest matches labels there, not in a test subfolder).
if [[ -f build/ci/CTestTestfile.cmake ]]; then
  pmc_record_excluded asan build/ci -L '^e2e$' "$e2e_reason"
else
  echo "asan: no build/ci: the e2e tests left out here are not counted"
fi
test_budget="${PMC_CI_BUDGET_asan_test:-1800}"
test_end=$((SECONDS + test_budget))
failed=()
for dir in build/asan/tests/*/; do
  [[ -f "$dir/CTestTestfile.cmake" ]] || continue
  area="$(basename "$dir")"
  ls "$dir"/test_* >/dev/null 2>&1 || continue  # an e2e-only folder: nothing built here
  n_heavy=0
  while read -r t; do
    [[ -n "$t" && -n "${HEAVY[$t]:-}" ]] || continue
    echo "asan: skipped $t: not run under ASan (size): ${HEAVY[$t]}" >>"$PMC_CI_RESULTS/skipped-asan"
    n_heavy=$((n_heavy + 1))
  done < <(ctest --test-dir "$dir" -N -R "$heavy_re" 2>/dev/null | sed -n 's/^ *Test *#[0-9]*: //p')
  pmc_record asan 0 0 "$n_heavy"
  junit="$PMC_ROOT/build/asan/ctest-$area.xml"
  rm -f "$junit"
  rc=0
  pmc_phase asan "test_$area" $((test_end - SECONDS)) --log "build/asan/ctest-$area.log" \
    ctest --test-dir "$dir" -j "$PMC_JOBS" --timeout 300 --output-on-failure -E "$heavy_re" \
    -LE '^e2e$' --output-junit "$junit" || rc=$?
  pmc_record_ctest asan "$junit"
  ((rc == 0)) || failed+=("$area")
done
((${#failed[@]} == 0)) || { echo "asan: failed areas: ${failed[*]}"; exit 1; }
