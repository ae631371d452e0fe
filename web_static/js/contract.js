// The contract as this server serves it, read once when the page starts: the OpenAPI document
// (GET /api/v1/openapi.json: fields, ranges, defaults, units, enums) and the sea-state presets
// (GET /api/v1/sea-states). The forms are built from these, so the page holds no copy of them.
// Until both have been read the page shows why it waits and tries again with the streams'
// back-off; a new access key tries again at once.

import { api } from './api.js';
import { backoffDelay } from './socket.js';
import { fieldAt, fieldsOf, queryField, schemaAt } from './schema.js';

export class Contract {
  constructor(doc, seaStates) {
    this.doc = doc;
    this.seaStates = seaStates;   // [{sea_state, hs_m, t1_s}], 0 up, as the server answers
  }

  // The field at `pointer` of component `name` ("TwinConfig", "/sea/hs_m").
  field(name, pointer) { return fieldAt(this.doc, name, pointer); }
  // The fields of the object at `pointer` of component `name`, in the document's order.
  fields(name, pointer = '') { return fieldsOf(this.doc, schemaAt(this.doc, name, pointer), pointer); }
  // The query parameter `name` of `method` on `path` ("/api/v1/twins", "get", "limit").
  query(path, method, name) { return queryField(this.doc, path, method, name); }
  // TwinConfig, the configuration every twin has (its fields are the forms' fields).
  config(pointer) { return this.field('TwinConfig', pointer); }
  configFields(pointer = '') { return this.fields('TwinConfig', pointer); }
}

export class ContractLoader {
  // onWait({attempt, retryInMs, error}) while it cannot read the documents.
  constructor(onWait) {
    this.onWait = onWait;
    this.attempt = 0;
    this.wake = null;
  }

  // Resolves with the Contract once both documents have been read.
  async load() {
    for (;;) {
      try {
        const [doc, seas] = await Promise.all([api.openapi(), api.seaStates()]);
        if (!doc.data || !doc.data.components || !seas.data || !Array.isArray(seas.data.items)) {
          throw new Error('the server answered something that is not its API description');
        }
        return new Contract(doc.data, seas.data.items);
      } catch (error) {
        const retryInMs = backoffDelay(this.attempt);
        this.attempt += 1;
        this.onWait({ attempt: this.attempt, retryInMs, error });
        await new Promise(resolve => {
          const timer = setTimeout(resolve, retryInMs);
          this.wake = () => { clearTimeout(timer); resolve(); };
        });
        this.wake = null;
      }
    }
  }

  // Tries again now (e.g. after an access key was given).
  retryNow() { if (this.wake) this.wake(); }
}
