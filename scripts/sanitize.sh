#!/usr/bin/env bash
# CI's sanitizer job (docs/fuzzing.md): builds eyeray with AddressSanitizer and
# UndefinedBehaviorSanitizer (clang, -O1 -g) in build-sanitize/, the libFuzzer targets of
# fuzz/ in the same tree (scripts/fuzz.sh runs them), and runs the unit tests, a slice of the
# slow ones and the fuzz corpus replay under the sanitizers. Any report fails the test it
# happens in.
#   bash scripts/sanitize.sh          the CI slice
#   bash scripts/sanitize.sh --all    every test (an hour on 2 cores)
# Extra arguments go to ctest (e.g. -R Mesh).
set -euo pipefail
cd "$(dirname "$0")/.."

build=${EYERAY_SANITIZE_BUILD:-build-sanitize}
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" \
  -DEYERAY_SANITIZE=ON -DEYERAY_FUZZ=ON -DEYERAY_BUILD_PYTHON=OFF -DEYERAY_BUILD_BENCHMARKS=OFF
cmake --build "$build" -j"$(nproc)"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}

# The slow tests left out of the CI slice: each took more than 30 s under the sanitizers (on 2
# busy cores; the whole suite there: 62 min), and the layering test, which only compiles.
slow=(
  Cli.ValidateAcceptsEveryExample
  CliDataset.WholeConcurrentShardsMergedAndKilledRunsAgreeByteForByte
  CliSequence.RendersNumberedFramesOfKeyFramedFields
  CliTruth.SecondEyeIsWrittenWithItsOwnSection
  CorneaLighting.MneeIrradianceMatchesBruteForcePathTracing
  DatasetParallel.ThreeWorkersMatchOneRun
  DatasetRun.ARecordWithoutItsFilesIsRedoneAndNotMerged
  DatasetRun.ASampleAnotherRunIsRenderingIsLeftToIt
  DatasetRun.WholeShardedMergedAndResumedAreTheSameBytes
  DatasetSlurm.JobArrayMatchesOneRun
  DistanceToEllipse.MatchesBruteForceGenericPoints
  Eyelashes.CurveHitsAgreeWithTheIndependentTest
  Eyelashes.SegmentTestAgreesWithBruteForce
  Eyelashes.TruthOcclusionAgreesWithEmbreeAlongTheExactRays
  Face.EyelidMarginsLieOnTheLabelBoundaries
  Face.OcclusionFlagsAgreeWithTheLabels
  Face.PeriocularSkinHidesNothingTheLidsShow
  Face.RenderConsistencyHoldsWithTheFace
  Face.RigidMotionOfTheWholeSceneLeavesTheImageUnchanged
  Face.TriangleHitsAgreeWithAnIndependentTest
  Face.VisiblePupilAreaAgreesWithAFineGrid
  Face.VisiblePupilAreaAgreesWithTheCoverage
  Face.VisiblePupilFallsMonotonicallyThroughABlink
  Face.VisiblePupilFractionFallsMonotonicallyThroughABlink
  Glints.ImageEllipseMatchesSampledReflectionOfTheLedSphere
  Head.BadHeadsAreRefused
  Head.BodyMeshIsClosedAndConsistentlyOriented
  Head.EveryViewSeesOnlyOuterSurfaces
  Head.FaceEdgesLieInsideTheBody
  Head.HidesNothingOfTheEyesTheLidsShowFromTheFront
  Head.OcclusionFlagsAgreeWithTheLabels
  Head.RenderedPupilLiesOnItsContour
  Layering.ModulesSeeOnlyTheModulesBelow
  MotionBlur.BlurredPupilCentroidIsTheTimeAveragedEllipseCentre
  MotionBlur.RollingShutterRowsMatchEachRowsEllipse
  PupilAndIrisContours.MatchBruteForceForwardTracing
  RefractionWithCap.PrefersAPathThroughTheCapWheneverOneExists
  Render.EmptyPixelBoundIsConservative
  Render.ThresholdPupilFitOnTheRadianceImageMatchesTheTruthEllipse
  RenderConsistency.PupilCoverageIsoLineMatchesTheAnalyticEllipse
  TwoEyes.NearEyeHidesTheFarPupilsAreaAndMargins
  TwoEyes.SecondEyesMarginsEqualTheEyeAloneWithItsFace
  TwoEyes.SecondPupilCoverageLiesOnItsContour
  Visibility.LimbusAgreesWithRayCastingAndBruteForce
)
# Tests that measure or limit the process's own memory (its peak RSS, a run under an
# address-space limit): the sanitizers' shadow memory changes exactly that (AddressSanitizer
# cannot map its shadow under a 3 GB RLIMIT_AS), so these run only in the normal build.
memory_measuring=(
  RenderMemory.TheEstimateIsWithinAFifthOfTheMeasuredPeak
  RenderMemory.TheCliRefusesARenderThatCannotFit
  RenderMemory.TheLimitIsTheLeastOfTheSystemsLimits
)
slice=(-E "^($(IFS='|'; echo "${slow[*]} ${memory_measuring[*]}" | tr ' ' '|'))\$" --timeout 300)
if [ "${1:-}" = "--all" ]; then
  shift
  slice=(-E "^($(IFS='|'; echo "${memory_measuring[*]}"))\$" --timeout 1800)
fi
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" "${slice[@]}" "$@"
