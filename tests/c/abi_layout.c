/* Prints sizeof and field offsets of the ABI structs as the C compiler lays them out; the C#
 * binding test compares its own layout against this. */
#include <stddef.h>
#include <stdio.h>
#include "dragonpath.h"

#define S(T) printf("%s sizeof %zu\n", #T, sizeof(T))
#define F(T, f) printf("%s %s %zu\n", #T, #f, offsetof(T, f))

int main(void) {
    S(DpVec3); S(DpQuat);
    S(DpVec3d); F(DpVec3d, y); F(DpVec3d, z);
    S(DpGeoFrame); F(DpGeoFrame, lon_deg); F(DpGeoFrame, height_m);
    S(DpPose); F(DpPose, orientation); F(DpPose, vfov_deg); F(DpPose, far_m);
    S(DpSceneInfo); F(DpSceneInfo, min_voxel_m); F(DpSceneInfo, bounds_min); F(DpSceneInfo, bytes_in_memory);
    S(DpBakeParams); F(DpBakeParams, ceiling_m);
    S(DpBakeMesh); F(DpBakeMesh, positions); F(DpBakeMesh, indices); F(DpBakeMesh, triangle_labels); F(DpBakeMesh, label_names); F(DpBakeMesh, label_count);
    S(DpLocationSample); F(DpLocationSample, leaf); F(DpLocationSample, point); F(DpLocationSample, eye); F(DpLocationSample, forward); F(DpLocationSample, vfov_deg);
    S(DpPlannerParams); F(DpPlannerParams, mode); F(DpPlannerParams, seed); F(DpPlannerParams, deadline_ms); F(DpPlannerParams, viewer_combine); F(DpPlannerParams, min_compatibility); F(DpPlannerParams, below_floor); F(DpPlannerParams, chains); F(DpPlannerParams, replan_hysteresis); F(DpPlannerParams, keep_in_view); F(DpPlannerParams, view_margin_deg); F(DpPlannerParams, min_step_separation_m);
    S(DpReplanRequest); F(DpReplanRequest, pose); F(DpReplanRequest, has_creature); F(DpReplanRequest, creature_position); F(DpReplanRequest, creature_heading); F(DpReplanRequest, actions_done); F(DpReplanRequest, creature_curve); F(DpReplanRequest, creature_curve_length_m); F(DpReplanRequest, creature_speed_mps); F(DpReplanRequest, handover_lead_ms);
    S(DpWaypoint); F(DpWaypoint, action); F(DpWaypoint, fixed); F(DpWaypoint, curve_t); F(DpWaypoint, visibility); F(DpWaypoint, flags); F(DpWaypoint, look_pitch_deg); F(DpWaypoint, step);
    S(DpCostBreakdown); F(DpCostBreakdown, total);
    S(DpPlanMetrics); F(DpPlanMetrics, plan_ms); F(DpPlanMetrics, iterations); F(DpPlanMetrics, flags);
    S(DpLeafInfo); F(DpLeafInfo, size_m); F(DpLeafInfo, visibility);
    S(DpPointInfo); F(DpPointInfo, flags); F(DpPointInfo, flyable); F(DpPointInfo, label); F(DpPointInfo, clearance_m); F(DpPointInfo, obstacle_distance_m);
    S(DpSegmentHit); F(DpSegmentHit, point); F(DpSegmentHit, distance_m); F(DpSegmentHit, leaf); F(DpSegmentHit, label);
    S(DpBlockCheck); F(DpBlockCheck, at_length_m);
    S(DpWorldParams); F(DpWorldParams, bounds_min); F(DpWorldParams, bounds_max); F(DpWorldParams, min_voxel_m); F(DpWorldParams, max_leaf_m); F(DpWorldParams, clearance_m); F(DpWorldParams, ceiling_y_m); F(DpWorldParams, default_label);
    S(DpUpdateInfo); F(DpUpdateInfo, nodes_rebuilt); F(DpUpdateInfo, leaves_removed); F(DpUpdateInfo, leaves_inserted); F(DpUpdateInfo, update_ms);
    S(DpObstacle); F(DpObstacle, kind); F(DpObstacle, a); F(DpObstacle, b); F(DpObstacle, radius_m); F(DpObstacle, rotation);
    S(DpStreamParams); F(DpStreamParams, radius_m); F(DpStreamParams, unload_margin_m); F(DpStreamParams, budget_bytes);
    S(DpStreamStats); F(DpStreamStats, pending); F(DpStreamStats, resident_bytes); F(DpStreamStats, version); F(DpStreamStats, load_ms_p50); F(DpStreamStats, load_errors);
    return 0;
}
