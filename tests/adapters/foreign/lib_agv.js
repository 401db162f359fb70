// VDA 5050 2.0 vehicles that are not ours: coatyio's vda-5050-lib (npm, pinned by
// scripts/foreign-vehicles), an AgvController with the library's VirtualAgvAdapter each, on
// one broker. The harness only starts them; orders, actions, states and motion are the
// library's.
// usage: node lib_agv.js '{"broker": "mqtt://127.0.0.1:1883", "interface": "uagv",
//   "manufacturer": "coaty", "mapId": "e2e", "speed": 1.0,
//   "vehicles": [{"serial": "agv-1", "x": 5.5, "y": 8.5, "theta": 0}]}'
// Runs until SIGTERM or SIGINT, then stops the vehicles (they say OFFLINE).
"use strict";
const { AgvController, VirtualAgvAdapter } = require("vda-5050-lib");

// A bug of vda-5050-lib 1.4.0 worked round here (theirs, not the master's): its 2.0 validator
// and controller read an instantActions message's actions from the key "instantActions" (the
// key of VDA 5050 1.1), while the 2.0 schema and text call it "actions"; as it is, every
// instant action the master sends (cancelOrder, stateRequest, startPause, ...) would be
// refused as invalid. The harness hands the library the message under both keys.
const processInstantActions = AgvController.prototype._processInstantActions;
AgvController.prototype._processInstantActions = function (message) {
  if (message && Array.isArray(message.actions) && message.instantActions === undefined) {
    const { actions, ...rest } = message;
    message = { ...rest, instantActions: actions };
  }
  return processInstantActions.call(this, message);
};

// A second bug of vda-5050-lib 1.4.0 worked round here (theirs): when it stitches an order
// update onto its base it appends the stitching node's actions to that node again, and their
// action states, although VDA 5050 2.0 section 6.6.2 says the stitching node's contents are
// not changed and the AGV keeps using the first order's instructions (the master sends the
// node unchanged, with its actions, as it must). A pick on the stitching node then runs twice:
// the second fails ("load already picked") and the library recurses on the duplicate actionId
// until its stack overflows. The harness takes out of the stitching node the actions the
// vehicle already has there.
const acceptOrder = AgvController.prototype._acceptOrder;
AgvController.prototype._acceptOrder = function (order, mode) {
  if (mode === "stitch" && this.currentOrder) {
    const known = new Set(this.currentOrder.nodes.flatMap(n => n.actions.map(a => a.actionId)));
    const [first, ...rest] = order.nodes;
    const actions = first.actions.filter(a => !known.has(a.actionId));
    order = { ...order, nodes: [{ ...first, actions }, ...rest] };
  }
  return acceptOrder.call(this, order, mode);
};

async function main() {
  const options = JSON.parse(process.argv[2]);
  const controllers = [];
  for (const v of options.vehicles) {
    const controller = new AgvController(
      { manufacturer: options.manufacturer, serialNumber: v.serial },
      {
        interfaceName: options.interface || "uagv",
        transport: { brokerUrl: options.broker },
        vdaVersion: "2.0.0",
      },
      { agvAdapterType: VirtualAgvAdapter },
      {
        initialPosition: { mapId: options.mapId, x: v.x, y: v.y, theta: v.theta || 0, lastNodeId: "" },
        vehicleSpeed: options.speed || 1.0,
        tickRate: 10,
      },
    );
    await controller.start();
    controllers.push(controller);
  }
  console.log(`started ${controllers.length} vda-5050-lib vehicles`);
  let stopping = false;
  const stop = async () => {
    if (stopping) return;
    stopping = true;
    await Promise.all(controllers.map(c => c.stop().catch(() => undefined)));
    process.exit(0);
  };
  process.on("SIGTERM", stop);
  process.on("SIGINT", stop);
}

main().catch(error => {
  console.error(error);
  process.exit(1);
});
